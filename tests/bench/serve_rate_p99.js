// tests/bench/serve_rate.sh: wake-up and compute p99 per arm from an MCAP recording of the sample
// rings (read with @mcap/core's stream reader, CDR decoded with tests/tools/serve_lib.js).
// usage: node serve_rate_p99.js FILE.mcap   prints "<arm> <records> <wake p99 us> <compute p99 us>"
"use strict";

const fs = require("fs");
const path = require("path");
const root = process.env.TELEMAND_NPM_MODULES;
const { McapStreamReader } = require(path.join(root, "@mcap/core"));
const { loadDecompressHandlers } = require(path.join(root, "@mcap/support"));
const lib = require(path.join(__dirname, "..", "tools", "serve_lib.js"));

async function main() {
  const decompressHandlers = await loadDecompressHandlers();
  const stream = new McapStreamReader({ decompressHandlers });
  stream.append(fs.readFileSync(process.argv[2]));
  const schemas = new Map();
  const channels = new Map();
  const values = new Map(); // arm -> { wake: [], compute: [] }
  for (let rec; (rec = stream.nextRecord()); ) {
    if (rec.type === "Schema") schemas.set(rec.id, rec);
    if (rec.type === "Channel") {
      const s = schemas.get(rec.schemaId);
      const schema = lib.parseRos2msg(s.name, Buffer.from(s.data).toString("utf8"));
      channels.set(rec.id, { topic: rec.topic, schema });
    }
    if (rec.type === "Message") {
      const ch = channels.get(rec.channelId);
      if (!ch.topic.includes("/sample/")) continue;
      const { value } = lib.decodeCdr(ch.schema, rec.data);
      const arm = ch.topic.split("/").pop();
      if (!values.has(arm)) values.set(arm, { wake: [], compute: [] });
      values.get(arm).wake.push(Number(value.wake_latency_ns));
      values.get(arm).compute.push(Number(value.compute_ns));
    }
  }
  // p99: the value at rank ceil(0.99 n) of the sorted values.
  const p99 = (v) => v.sort((a, b) => a - b)[Math.max(0, Math.ceil(0.99 * v.length) - 1)] / 1000;
  for (const arm of ["operator_left", "operator_right", "avatar_left", "avatar_right"]) {
    const v = values.get(arm) || { wake: [], compute: [] };
    console.log(`${arm} ${v.wake.length} ${v.wake.length ? p99(v.wake).toFixed(1) : "-"} ${v.compute.length ? p99(v.compute).toFixed(1) : "-"}`);
  }
}

main().catch((e) => {
  console.error(`serve_rate_p99: ${e.stack || e}`);
  process.exit(1);
});
