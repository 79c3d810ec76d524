// Reference check of a `telemandctl record --format mcap` file against CSV recordings of the same
// rings (the CSV writer is an independent path through telemandctl).
//
//   node mcap_reference_check.js NODE_MODULES FILE.mcap FILE1.csv [FILE2.csv ...]
//   node mcap_reference_check.js NODE_MODULES FILE.mcap -     (every check but the CSV comparison)
//
// The MCAP is read with the format's reference reader (@mcap/core McapIndexedReader through the
// summary section, with @mcap/support's decompressors, and McapStreamReader for a linear pass
// that validates every chunk CRC). Each message is decoded from its channel's ros2msg schema by
// the CDR decoder below, written from the CDR rules (OMG DDS-XTypes 7.4, XCDR1 little endian:
// 4-byte encapsulation header 00 01 00 00, every primitive aligned to its own size counted from
// the end of that header, a string as uint32 length including the NUL, the bytes, the NUL;
// fixed-size arrays without a length) — not from telemandctl's code. Each CSV row must equal the
// corresponding message value for value (doubles bit for bit, 64-bit integers exactly).
//
// The recorders attach one after another and all end when the daemon stops (their final drain
// takes its last record), so per ring the shorter of the CSV rows and the MCAP messages must be
// the tail of the longer: that tail is compared record by record (a lost, extra or reordered
// record shifts every later value), and "rows/messages" per ring are printed.
// Prints one line "mcap-check ok: ..." with the figures; any mismatch: a message and exit 1.
"use strict";

const fs = require("fs");
const path = require("path");

const [nodeModules, mcapPath, ...csvPaths] = process.argv.slice(2);
if (!nodeModules || !mcapPath || csvPaths.length === 0) {
  console.error("usage: node mcap_reference_check.js NODE_MODULES FILE.mcap FILE.csv...");
  process.exit(2);
}
for (const pkg of ["@mcap/core", "@mcap/support", "@foxglove/crc"]) {
  if (!fs.existsSync(path.join(nodeModules, pkg))) {
    console.error(`mcap-check: ${pkg} is missing in ${nodeModules}; run \`make npm-deps\` (npm ci in tests/npm)`);
    process.exit(2);
  }
}
const { McapIndexedReader, McapStreamReader } = require(path.join(nodeModules, "@mcap/core"));
const { loadDecompressHandlers } = require(path.join(nodeModules, "@mcap/support"));
const { crc32 } = require(path.join(nodeModules, "@foxglove/crc"));

function fail(msg) {
  console.error("mcap-check FAILED: " + msg);
  process.exit(1);
}

// --- ros2msg schema: "<type> <name>" lines, '#' comments -------------------------------------
function parseSchema(text) {
  const fields = [];
  for (const raw of text.split("\n")) {
    const line = raw.replace(/#.*/, "").trim();
    if (line === "") continue;
    if (line.startsWith("===")) break;  // dependencies would follow; telemand's messages are flat
    const m = /^([a-z0-9_]+)(?:\[(\d+)\])?\s+([A-Za-z][A-Za-z0-9_]*)$/.exec(line);
    if (!m) fail(`schema line not understood: '${line}'`);
    fields.push({ type: m[1], count: m[2] === undefined ? 0 : Number(m[2]), name: m[3] });
  }
  return fields;
}

const kPrimitive = {
  bool: 1, int8: 1, uint8: 1, int16: 2, uint16: 2, int32: 4, uint32: 4, int64: 8, uint64: 8,
  float32: 4, float64: 8,
};

// --- CDR decoder ---------------------------------------------------------------------------
function decodeCdr(fields, bytes) {
  if (bytes.length < 4) fail("CDR message shorter than its encapsulation header");
  if (bytes[0] !== 0x00 || bytes[1] !== 0x01) fail(`CDR encapsulation ${bytes[0]} ${bytes[1]} is not CDR_LE (0 1)`);
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const origin = 4;
  let pos = origin;
  const align = (n) => {
    const rel = pos - origin;
    pos += (n - (rel % n)) % n;
  };
  const need = (n) => {
    if (pos + n > bytes.length) fail(`CDR message ends at ${bytes.length}, field needs ${pos + n}`);
  };
  const utf8 = new TextDecoder("utf-8", { fatal: true });
  const one = (type) => {
    if (type === "string") {
      align(4);
      need(4);
      const len = view.getUint32(pos, true);
      pos += 4;
      if (len === 0) fail("CDR string of length 0 (must count its NUL)");
      need(len);
      if (bytes[pos + len - 1] !== 0) fail("CDR string without its terminating NUL");
      const s = utf8.decode(bytes.subarray(pos, pos + len - 1));
      pos += len;
      return s;
    }
    const size = kPrimitive[type];
    if (size === undefined) fail(`schema type '${type}' is not a primitive`);
    align(size);
    need(size);
    let v;
    switch (type) {
      case "bool": v = bytes[pos] !== 0; break;
      case "int8": v = view.getInt8(pos); break;
      case "uint8": v = view.getUint8(pos); break;
      case "int16": v = view.getInt16(pos, true); break;
      case "uint16": v = view.getUint16(pos, true); break;
      case "int32": v = view.getInt32(pos, true); break;
      case "uint32": v = view.getUint32(pos, true); break;
      case "int64": v = view.getBigInt64(pos, true); break;
      case "uint64": v = view.getBigUint64(pos, true); break;
      case "float32": v = view.getFloat32(pos, true); break;
      case "float64": v = view.getFloat64(pos, true); break;
    }
    pos += size;
    return v;
  };
  const out = [];
  for (const f of fields) {
    if (f.count === 0) {
      out.push({ name: f.name, type: f.type, value: one(f.type), element: -1 });
    } else {
      for (let i = 0; i < f.count; ++i) out.push({ name: f.name, type: f.type, value: one(f.type), element: i });
    }
  }
  if (pos !== bytes.length) fail(`CDR message has ${bytes.length - pos} bytes after its last field`);
  return out;
}

// --- CSV (RFC 4180) ------------------------------------------------------------------------
function parseCsv(text) {
  const rows = [];
  let row = [], cell = "", quoted = false;
  for (let i = 0; i < text.length; ++i) {
    const c = text[i];
    if (quoted) {
      if (c === '"' && text[i + 1] === '"') { cell += '"'; ++i; }
      else if (c === '"') quoted = false;
      else cell += c;
    } else if (c === '"') quoted = true;
    else if (c === ",") { row.push(cell); cell = ""; }
    else if (c === "\n") { row.push(cell); rows.push(row); row = []; cell = ""; }
    else if (c !== "\r") cell += c;
  }
  if (cell !== "" || row.length > 0) { row.push(cell); rows.push(row); }
  return rows;
}

function csvDouble(cell) {
  if (cell === "nan" || cell === "-nan") return NaN;
  if (cell === "inf") return Infinity;
  if (cell === "-inf") return -Infinity;
  if (!/^-?\d+(\.\d+)?(e[+-]?\d+)?$/.test(cell)) fail(`CSV cell '${cell}' is not a number`);
  return Number(cell);
}

function equalCell(v, cell) {
  switch (v.type) {
    case "float64":
    case "float32":
      return Object.is(v.value, csvDouble(cell));  // bit for bit (also -0 and NaN)
    case "int64":
    case "uint64":
      return /^-?\d+$/.test(cell) && v.value === BigInt(cell);
    case "string":
      return v.value === cell;
    case "bool":
      return (v.value ? "1" : "0") === cell;
    default:
      return /^-?\d+$/.test(cell) && v.value === Number(cell);
  }
}

function show(v) {
  return typeof v.value === "bigint" ? v.value.toString() : JSON.stringify(v.value);
}

async function main() {
  const fileBytes = fs.readFileSync(mcapPath);
  const readable = {
    size: async () => BigInt(fileBytes.length),
    read: async (offset, size) => fileBytes.subarray(Number(offset), Number(offset + size)),
  };
  const decompressHandlers = await loadDecompressHandlers();
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });

  if (reader.header.profile !== "") fail(`header profile '${reader.header.profile}', expected ''`);
  if (!/^telemand \d+\.\d+\.\d+$/.test(reader.header.library)) fail(`header library '${reader.header.library}'`);
  const stats = reader.statistics;
  if (stats === undefined) fail("no Statistics record in the summary");
  if (reader.chunkIndexes.length === 0) fail("no ChunkIndex records in the summary");
  for (const op of [0x03, 0x04, 0x08, 0x0b]) {
    if (!reader.summaryOffsetsByOpcode.has(op)) fail(`no SummaryOffset for opcode 0x${op.toString(16)}`);
  }

  // CRCs: the data section (DataEnd) and the summary (Footer), computed here with @foxglove/crc.
  const dataEnd = Number(reader.dataEndOffset);
  if (fileBytes[dataEnd] !== 0x0f) fail(`no DataEnd record at ${dataEnd}`);
  const dv = new DataView(fileBytes.buffer, fileBytes.byteOffset, fileBytes.byteLength);
  const dataCrc = dv.getUint32(dataEnd + 9, true);
  if (dataCrc === 0 || dataCrc !== crc32(fileBytes.subarray(0, dataEnd))) fail(`data section CRC ${dataCrc} wrong`);
  const footerAt = fileBytes.length - 8 - 29;
  if (fileBytes[footerAt] !== 0x02) fail("no Footer record before the trailing magic");
  const summaryStart = Number(reader.footer.summaryStart);
  const summaryCrc = dv.getUint32(footerAt + 9 + 16, true);
  if (summaryCrc === 0 || summaryCrc !== crc32(fileBytes.subarray(summaryStart, footerAt + 9 + 16))) {
    fail(`summary CRC ${summaryCrc} wrong`);
  }

  // Linear pass: every chunk's CRC validated by the reference stream reader.
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  stream.append(fileBytes);
  let streamMessages = 0, streamChunks = 0;
  for (let rec; (rec = stream.nextRecord()); ) {
    if (rec.type === "Message") ++streamMessages;
    if (rec.type === "MessageIndex") ++streamChunks;  // counted per channel; only used as > 0
  }
  if (!stream.done()) fail("the stream reader did not reach the end of the file");

  // Every message through the index, decoded per schema.
  const schemas = new Map();
  for (const [id, ch] of reader.channelsById) {
    const schema = reader.schemasById.get(ch.schemaId);
    if (!schema) fail(`channel ${ch.topic} names schema ${ch.schemaId}, not in the summary`);
    if (schema.encoding !== "ros2msg") fail(`schema ${schema.name} encoding '${schema.encoding}'`);
    if (ch.messageEncoding !== "cdr") fail(`channel ${ch.topic} message encoding '${ch.messageEncoding}'`);
    if (!/^telemand_shm\/msg\/[A-Za-z]+$/.test(schema.name)) fail(`schema name '${schema.name}'`);
    if (!ch.topic.startsWith("/telemand/")) fail(`topic '${ch.topic}'`);
    schemas.set(id, parseSchema(new TextDecoder().decode(schema.data)));
  }
  const byChannel = new Map();
  const statusOffsets = new Set([0n]), devicesOffsets = [];
  let total = 0, minTime = null, maxTime = null;
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const fields = schemas.get(m.channelId);
    if (!fields) fail(`message on unknown channel ${m.channelId}`);
    const values = decodeCdr(fields, m.data);
    const field = (name) => { const v = values.find((x) => x.name === name); return v && v.value; };
    const stamp = field("stamp_ns");
    if (stamp === undefined || m.publishTime !== stamp) fail(`message publish_time ${m.publishTime} is not its stamp_ns`);
    // log_time: the run clock (docs/recording.md). A lockstep run's status records are stamped
    // with CLOCK_MONOTONIC: their log_time is sim_time_ns; a devices record's is its stamp moved
    // by a status record's (stamp_ns - sim_time_ns), checked below once every status is known.
    const topic = reader.channelsById.get(m.channelId).topic;
    if (topic === "/telemand/status" && field("clock_mode") === "lockstep") {
      if (m.logTime !== field("sim_time_ns")) fail(`status log_time ${m.logTime} is not its sim_time_ns`);
      statusOffsets.add(stamp - m.logTime);
    } else if (topic === "/telemand/devices") {
      devicesOffsets.push(stamp - m.logTime);
    } else if (m.logTime !== stamp) {
      fail(`${topic}: log_time ${m.logTime} is not its stamp_ns ${stamp}`);
    }
    if (!byChannel.has(m.channelId)) byChannel.set(m.channelId, []);
    byChannel.get(m.channelId).push({ sequence: m.sequence, values });
    ++total;
    if (minTime === null || m.logTime < minTime) minTime = m.logTime;
    if (maxTime === null || m.logTime > maxTime) maxTime = m.logTime;
  }
  // The indexed reader yields log-time order; a multi-writer ring (events) is in ticket order,
  // which its stamps need not follow. In file order (sequence) every channel counts 1, 2, ...
  for (const [id, list] of byChannel) {
    list.sort((a, b) => a.sequence - b.sequence);
    list.forEach((m, i) => {
      if (m.sequence !== i + 1) fail(`channel ${id}: sequence ${m.sequence}, expected ${i + 1}`);
    });
    byChannel.set(id, list.map((m) => m.values));
  }
  if (devicesOffsets.filter((d) => d === 0n).length > 1 && statusOffsets.size > 1) {
    fail("devices records keep their CLOCK_MONOTONIC stamp as log_time in a lockstep run");
  }
  for (const d of devicesOffsets) {
    if (!statusOffsets.has(d)) fail(`a devices record's log_time is off its stamp by ${d}, no status record's offset`);
  }
  if (BigInt(total) !== stats.messageCount) fail(`read ${total} messages, statistics say ${stats.messageCount}`);
  if (streamMessages !== total) fail(`stream reader saw ${streamMessages} messages, indexed reader ${total}`);
  if (stats.messageStartTime !== minTime || stats.messageEndTime !== maxTime) fail("statistics start/end times");
  if (stats.channelCount !== reader.channelsById.size) fail("statistics channel count");
  if (stats.chunkCount !== reader.chunkIndexes.length) fail("statistics chunk count");
  for (const [id, ch] of reader.channelsById) {
    const n = (byChannel.get(id) || []).length;
    if (stats.channelMessageCounts.get(id) !== BigInt(n)) {
      fail(`${ch.topic}: statistics count ${stats.channelMessageCounts.get(id)}, read ${n}`);
    }
  }

  // Lossless: ArmSample cycles are contiguous on every sample channel.
  for (const [id, ch] of reader.channelsById) {
    const list = byChannel.get(id) || [];
    if (!ch.topic.startsWith("/telemand/sample/")) continue;
    if (list.length < 1000) fail(`${ch.topic}: only ${list.length} messages`);
    for (let i = 1; i < list.length; ++i) {
      const a = list[i - 1].find((v) => v.name === "cycle").value, b = list[i].find((v) => v.name === "cycle").value;
      if (b !== a + 1n) fail(`${ch.topic}: cycle ${a} followed by ${b} (a record lost)`);
    }
  }

  // CSV rows against the messages of the same ring.
  const topicToChannel = new Map();
  for (const [id, ch] of reader.channelsById) topicToChannel.set(ch.topic, id);
  const seenTopics = new Set();
  let compared = 0, rowsTotal = 0, values = 0;
  const perRing = [];
  const compareCsv = !(csvPaths.length === 1 && csvPaths[0] === "-");
  for (const csvPath of compareCsv ? csvPaths : []) {
    const rows = parseCsv(fs.readFileSync(csvPath, "utf8"));
    const header = rows.shift();
    if (!header || header[0] !== "ring") fail(`${csvPath}: no header starting with 'ring'`);
    const byRing = new Map();
    for (const r of rows) {
      if (r.length !== header.length) fail(`${csvPath}: a row of ${r.length} cells, the header has ${header.length}`);
      if (!byRing.has(r[0])) byRing.set(r[0], []);
      byRing.get(r[0]).push(r);
    }
    for (const [ring, ringRows] of byRing) {
      const topic = "/telemand/" + ring.split(".").join("/");
      const id = topicToChannel.get(topic);
      if (id === undefined) fail(`${csvPath}: ring ${ring} has no channel ${topic} in the MCAP`);
      seenTopics.add(topic);
      const msgs = byChannel.get(id) || [];
      // The recorder that attached later misses the first few records: compare the common tail.
      const n = Math.min(ringRows.length, msgs.length);
      if (n === 0) fail(`${ring}: ${ringRows.length} CSV rows, ${msgs.length} messages`);
      const skipM = msgs.length - n, skipC = ringRows.length - n;
      for (let i = 0; i < n; ++i) {
        const row = ringRows[skipC + i], vals = msgs[skipM + i];
        if (vals.length !== header.length - 1) fail(`${ring}: ${vals.length} values per message, ${header.length - 1} CSV columns`);
        for (let k = 0; k < vals.length; ++k) {
          const v = vals[k], col = header[k + 1];
          const nameOk = v.element < 0 ? col === v.name : col.startsWith(v.name + "_");
          if (!nameOk) fail(`${ring}: field ${v.name}[${v.element}] at CSV column '${col}'`);
          if (!equalCell(v, row[k + 1])) {
            fail(`${ring} row ${i + 1} column ${col}: message ${show(v)}, CSV '${row[k + 1]}'`);
          }
          ++values;
        }
        ++compared;
      }
      rowsTotal += ringRows.length;
      perRing.push(`${ring} ${ringRows.length}/${msgs.length}`);
    }
  }
  for (const [id, ch] of reader.channelsById) {
    if (compareCsv && !seenTopics.has(ch.topic) && (byChannel.get(id) || []).length > 0) {
      fail(`channel ${ch.topic} has messages but no CSV rows to compare with`);
    }
  }
  const compressions = [...new Set(reader.chunkIndexes.map((c) => c.compression || "none"))].join("/");
  console.log(`mcap-check ok: ${total} messages on ${reader.channelsById.size} channels in ` +
              `${reader.chunkIndexes.length} ${compressions} chunks (${fileBytes.length} bytes), ${compared} of them equal to ` +
              `${rowsTotal} CSV rows (${values} values); rows/messages per ring: ${perRing.join(", ")}`);
}

main().catch((e) => fail(e && e.stack ? e.stack : String(e)));
