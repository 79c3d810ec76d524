// Shared pieces of the `telemandctl serve` tests: loading the reference client (@foxglove/ws-protocol
// over ws from tests/npm/node_modules), a ros2msg schema parser and a CDR decoder written from the
// specifications (ROS 2 .msg interface definitions; OMG CDR, little-endian encapsulation
// 0x00 0x01, every primitive aligned to its size counted from the end of the 4-byte header), and
// small assertion helpers.
"use strict";

const path = require("path");

function loadModules() {
  const root = process.env.TELEMAND_NPM_MODULES;
  if (!root) {
    fail("TELEMAND_NPM_MODULES is not set (the ctest registration passes tests/npm/node_modules)");
  }
  try {
    const ws = require(path.join(root, "ws"));
    const fox = require(path.join(root, "@foxglove/ws-protocol"));
    return { WebSocket: ws.WebSocket || ws, FoxgloveClient: fox.FoxgloveClient };
  } catch (e) {
    fail(
      `cannot load ws / @foxglove/ws-protocol from ${root} (${e.message}); run \`make npm-deps\` ` +
        "(or `cd tests/npm && npm ci --ignore-scripts`) first",
    );
  }
}

function fail(message) {
  console.error(`FAIL: ${message}`);
  process.exit(1);
}

function check(cond, message) {
  if (!cond) fail(message);
}

// ---- ros2msg -------------------------------------------------------------------------------------
const PRIMITIVES = {
  bool: 1, byte: 1, char: 1, int8: 1, uint8: 1, int16: 2, uint16: 2, int32: 4, uint32: 4,
  int64: 8, uint64: 8, float32: 4, float64: 8,
};
const BUILTINS = {
  "builtin_interfaces/Time": [
    { type: "int32", name: "sec", array: null },
    { type: "uint32", name: "nanosec", array: null },
  ],
  "builtin_interfaces/Duration": [
    { type: "int32", name: "sec", array: null },
    { type: "uint32", name: "nanosec", array: null },
  ],
};

// Returns { root: [fields], types: { "pkg/Name": [fields] } }; a field is
// { type, name, array } with array null (scalar), -1 (unbounded or bounded sequence) or N (fixed).
function parseRos2msg(schemaName, text) {
  const sections = text.split(/^={10,}\s*$/m);
  const types = Object.assign({}, BUILTINS);
  let root = null;
  sections.forEach((section, i) => {
    let name = schemaName;
    const lines = section.split("\n");
    const fields = [];
    for (let raw of lines) {
      const line = raw.replace(/#.*$/, "").trim();
      if (line === "") continue;
      const msg = /^MSG:\s*(\S+)$/.exec(line);
      if (msg) {
        name = msg[1];
        continue;
      }
      const m = /^([A-Za-z0-9_/]+)(<=\d+)?(\[(<=)?(\d*)\])?\s+([A-Za-z0-9_]+)(\s*=.*|\s+.*)?$/.exec(line);
      if (!m) throw new Error(`schema ${schemaName}: cannot parse line '${raw}'`);
      if (m[7] && /^\s*=/.test(m[7])) continue; // a constant
      let array = null;
      if (m[3]) array = m[4] || m[5] === "" ? -1 : Number(m[5]);
      fields.push({ type: m[1], name: m[6], array });
    }
    if (i === 0) root = fields;
    else types[name] = fields;
  });
  const pkg = schemaName.includes("/") ? schemaName.split("/")[0] : "";
  const resolve = (t) => {
    if (PRIMITIVES[t] || t === "string" || t === "wstring") return t;
    if (types[t]) return t;
    const msgForm = t.replace(/\/msg\//, "/");
    if (types[msgForm]) return msgForm;
    if (!t.includes("/") && types[`${pkg}/${t}`]) return `${pkg}/${t}`;
    for (const k of Object.keys(types)) {
      if (k.endsWith(`/${t}`)) return k;
    }
    throw new Error(`schema ${schemaName}: type '${t}' is not defined in the schema`);
  };
  const fix = (fields) => fields.forEach((f) => (f.type = resolve(f.type)));
  fix(root);
  for (const k of Object.keys(types)) fix(types[k]);
  return { root, types };
}

class CdrReader {
  constructor(bytes) {
    this.view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    if (bytes.byteLength < 4) throw new Error("CDR payload shorter than its 4-byte header");
    const kind = this.view.getUint16(0, false);
    if (kind !== 0x0001) throw new Error(`CDR encapsulation 0x${kind.toString(16)} (expected 0x0001, CDR_LE)`);
    this.pos = 4;
  }
  align(n) {
    const rel = this.pos - 4;
    this.pos += (n - (rel % n)) % n;
  }
  need(n) {
    if (this.pos + n > this.view.byteLength) throw new Error(`CDR payload ends at ${this.view.byteLength}, need ${this.pos + n}`);
  }
  primitive(t) {
    const size = PRIMITIVES[t];
    this.align(size);
    this.need(size);
    const v = this.view;
    const p = this.pos;
    this.pos += size;
    switch (t) {
      case "bool": return v.getUint8(p) !== 0;
      case "byte": case "char": case "uint8": return v.getUint8(p);
      case "int8": return v.getInt8(p);
      case "int16": return v.getInt16(p, true);
      case "uint16": return v.getUint16(p, true);
      case "int32": return v.getInt32(p, true);
      case "uint32": return v.getUint32(p, true);
      case "int64": return v.getBigInt64(p, true);
      case "uint64": return v.getBigUint64(p, true);
      case "float32": return v.getFloat32(p, true);
      case "float64": return v.getFloat64(p, true);
    }
    throw new Error(`unknown primitive ${t}`);
  }
  string() {
    this.align(4);
    this.need(4);
    const n = this.view.getUint32(this.pos, true);
    this.pos += 4;
    this.need(n);
    const bytes = new Uint8Array(this.view.buffer, this.view.byteOffset + this.pos, n);
    this.pos += n;
    const end = n > 0 && bytes[n - 1] === 0 ? n - 1 : n;
    return Buffer.from(bytes.subarray(0, end)).toString("utf8");
  }
}

function decodeFields(r, schema, fields) {
  const out = {};
  for (const f of fields) {
    const one = () => {
      if (f.type === "string") return r.string();
      if (PRIMITIVES[f.type]) return r.primitive(f.type);
      return decodeFields(r, schema, schema.types[f.type]);
    };
    if (f.array === null) {
      out[f.name] = one();
    } else {
      let n = f.array;
      if (n < 0) {
        r.align(4);
        r.need(4);
        n = r.view.getUint32(r.pos, true);
        r.pos += 4;
      }
      const arr = [];
      for (let i = 0; i < n; ++i) arr.push(one());
      out[f.name] = arr;
    }
  }
  return out;
}

// Decodes one CDR payload; returns { value, consumed } (consumed counts the header).
function decodeCdr(schema, bytes) {
  const r = new CdrReader(bytes);
  const value = decodeFields(r, schema, schema.root);
  return { value, consumed: r.pos };
}

// A decoder for an advertised channel, checking its schema on the way.
function channelDecoder(ch) {
  if (ch.encoding === "cdr") {
    check(ch.schemaEncoding === "ros2msg", `channel ${ch.topic}: cdr messages need a ros2msg schema, found '${ch.schemaEncoding}'`);
    const schema = parseRos2msg(ch.schemaName, ch.schema);
    check(schema.root.length > 0, `channel ${ch.topic}: schema ${ch.schemaName} has no fields`);
    return (bytes) => {
      const { value, consumed } = decodeCdr(schema, bytes);
      const rest = bytes.byteLength - consumed;
      if (rest < 0 || rest >= 8) throw new Error(`decoded ${consumed} of ${bytes.byteLength} bytes`);
      return value;
    };
  }
  if (ch.encoding === "json") {
    check(ch.schemaEncoding === "jsonschema", `channel ${ch.topic}: json messages need a jsonschema schema`);
    JSON.parse(ch.schema);
    return (bytes) => JSON.parse(Buffer.from(bytes.buffer, bytes.byteOffset, bytes.byteLength).toString("utf8"));
  }
  fail(`channel ${ch.topic}: unexpected message encoding '${ch.encoding}'`);
  return null;
}

function toBigInt(v) {
  return typeof v === "bigint" ? v : BigInt(Math.round(Number(v)));
}

function sleep(ms) {
  return new Promise((r) => setTimeout(r, ms));
}

// Resolves when pred() is true (checked on every event loop turn); the caller's overall timeout
// guards against a hang.
async function until(pred, what, limitMs = 60000) {
  const start = Date.now();
  while (!pred()) {
    if (Date.now() - start > limitMs) fail(`gave up waiting for ${what} after ${limitMs / 1000} s`);
    await sleep(5);
  }
}

module.exports = { loadModules, fail, check, parseRos2msg, decodeCdr, channelDecoder, toBigInt, sleep, until };
