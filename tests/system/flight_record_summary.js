// Reads a flight record (an MCAP file the daemon's flight recorder wrote) with the format's
// reference reader, @mcap/core's McapIndexedReader through the summary section (with
// @mcap/support's decompressors, every chunk CRC validated), and prints one JSON line:
//   {"library": ..., "statistics": {"messages": N, "channels": C},
//    "schemas": {"<topic>": "<schema name>"},
//    "topics": {"<topic>": {"count": N, "first": "<log_time ns>", "last": "<log_time ns>",
//               "sequence_ok": bool, "ordered": bool}}}
// (times as decimal strings: 64-bit). The test (test_flight_recorder.cpp) compares these with
// the run's own record of the trigger. Exit 2 with a message when a package is missing.
//   node flight_record_summary.js NODE_MODULES FILE.mcap
"use strict";

const fs = require("fs");
const path = require("path");

const [nodeModules, mcapPath] = process.argv.slice(2);
if (!nodeModules || !mcapPath) {
  console.error("usage: node flight_record_summary.js NODE_MODULES FILE.mcap");
  process.exit(2);
}
for (const pkg of ["@mcap/core", "@mcap/support"]) {
  if (!fs.existsSync(path.join(nodeModules, pkg))) {
    console.error(`flight-record: ${pkg} is missing in ${nodeModules}; run \`make npm-deps\` (npm ci in tests/npm)`);
    process.exit(2);
  }
}
const { McapIndexedReader } = require(path.join(nodeModules, "@mcap/core"));
const { loadDecompressHandlers } = require(path.join(nodeModules, "@mcap/support"));

async function main() {
  const bytes = fs.readFileSync(mcapPath);
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  };
  const decompressHandlers = await loadDecompressHandlers();
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const out = { library: reader.header.library, statistics: null, schemas: {}, topics: {} };
  if (reader.statistics) {
    out.statistics = {
      messages: Number(reader.statistics.messageCount),
      channels: Number(reader.statistics.channelCount),
    };
  }
  const topicOf = new Map();
  for (const [id, ch] of reader.channelsById) {
    topicOf.set(id, ch.topic);
    const schema = reader.schemasById.get(ch.schemaId);
    out.schemas[ch.topic] = schema ? schema.name : "";
    out.topics[ch.topic] = { count: 0, first: null, last: null, sequence_ok: true, ordered: true };
  }
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const t = out.topics[topicOf.get(m.channelId)];
    t.count += 1;
    if (m.sequence !== t.count) t.sequence_ok = false;
    if (t.last !== null && m.logTime < BigInt(t.last)) t.ordered = false;
    if (t.first === null) t.first = m.logTime.toString();
    t.last = m.logTime.toString();
  }
  console.log(JSON.stringify(out));
}

main().catch((e) => {
  console.error("flight-record: " + (e && e.stack ? e.stack : e));
  process.exit(1);
});
