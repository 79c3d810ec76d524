// One reference client (@foxglove/ws-protocol FoxgloveClient over ws) for tests/bench/serve_rate.sh:
// subscribes to the four sample channels, skips the first second, then counts the messages of
// each for WINDOW_S seconds of wall time and prints one JSON line: per channel the count, the
// rate (count / window) and the cycles spanned (last - first + 1: every cycle received when the
// count equals it).
// usage: node serve_rate_client.js ws://127.0.0.1:PORT WINDOW_S LABEL
"use strict";

const path = require("path");
const root = process.env.TELEMAND_NPM_MODULES;
if (!root) {
  console.error("FAIL: TELEMAND_NPM_MODULES is not set (tests/npm/node_modules)");
  process.exit(1);
}
let WebSocket, FoxgloveClient;
try {
  const ws = require(path.join(root, "ws"));
  WebSocket = ws.WebSocket || ws;
  FoxgloveClient = require(path.join(root, "@foxglove/ws-protocol")).FoxgloveClient;
} catch (e) {
  console.error(`FAIL: cannot load ws / @foxglove/ws-protocol from ${root}: ${e.message}; run make npm-deps`);
  process.exit(1);
}

const [url, windowArg, label] = process.argv.slice(2);
const windowS = Number(windowArg);
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const stats = new Map(); // subscription id -> { topic, n, first, last }
let counting = false;
client.on("error", (e) => {
  console.error(`FAIL: ${e.message || e}`);
  process.exit(1);
});
client.on("advertise", (channels) => {
  for (const ch of channels.filter((c) => c.topic.includes("/sample/"))) {
    stats.set(client.subscribe(ch.id), { topic: ch.topic, n: 0, first: null, last: null });
  }
  setTimeout(() => {
    counting = true;
    const t0 = process.hrtime.bigint();
    setTimeout(() => {
      const wall = Number(process.hrtime.bigint() - t0) / 1e9;
      const out = { label, window_s: wall, channels: {} };
      for (const s of stats.values()) {
        out.channels[s.topic] = { messages: s.n, rate_hz: s.n / wall, cycles_spanned: s.first === null ? 0 : s.last - s.first + 1 };
      }
      console.log(JSON.stringify(out));
      ws.close();
      process.exit(0);
    }, windowS * 1000);
  }, 1000);
});
client.on("message", ({ subscriptionId, data }) => {
  if (!counting) return;
  const s = stats.get(subscriptionId);
  if (s === undefined) return;
  // cycle: the second field of ArmSample (stamp_ns uint64 at CDR offset 4..12, cycle uint64 next).
  const cycle = Number(data.getBigUint64(4 + 8, true));
  if (s.first === null) s.first = cycle;
  s.last = cycle;
  s.n++;
});
