// `telemandctl serve` with the protocol's reference client (@foxglove/ws-protocol FoxgloveClient
// over ws): serverInfo, the advertised channels and their schemas, subscribe, decode, unsubscribe.
// usage: node serve_client_test.js ws://127.0.0.1:PORT SAMPLES_PER_CHANNEL
//
// Checks worked out from the protocol document (foxglove.websocket.v1) and the daemon's
// configuration (1 kHz cycle: a sample ring's records have consecutive cycle numbers and stamps
// 1 ms apart; the message data frame's timestamp is the record's stamp_ns), not from serve's code.
"use strict";

const lib = require("./serve_lib");
const { check, fail, until } = lib;
const { WebSocket, FoxgloveClient } = lib.loadModules();

const url = process.argv[2];
const wanted = Number(process.argv[3] || 2000);
const SAMPLE_RINGS = ["operator_left", "operator_right", "avatar_left", "avatar_right"];

// docs/foxglove/telemand.json: every message path names an advertised topic and a field of its
// schema (an index within the fixed array's length). The link ring exists only in the split
// roles (operator / avatar), not in this role-both run: its paths are listed, not checked.
function checkLayout(channels) {
  const file = require("path").join(__dirname, "..", "..", "docs", "foxglove", "telemand.json");
  const layout = JSON.parse(require("fs").readFileSync(file, "utf8"));
  const byTopic = new Map(channels.map((c) => [c.topic, c]));
  let checked = 0;
  const skipped = new Set();
  for (const [panel, cfg] of Object.entries(layout.configById)) {
    const paths = (cfg.paths || []).map((p) => p.value).concat(cfg.topicPath ? [cfg.topicPath] : []);
    for (const value of paths) {
      const m = /^(\/[A-Za-z0-9_/]+)(?:\.([A-Za-z0-9_]+)(?:\[(\d+)\])?)?$/.exec(value);
      check(m, `${panel}: cannot read the message path '${value}'`);
      const [, topic, field, index] = m;
      if (topic === "/telemand/link") {
        skipped.add(topic);
        continue;
      }
      const ch = byTopic.get(topic);
      check(ch, `${panel}: topic ${topic} is not advertised`);
      if (field !== undefined) {
        if (ch.encoding === "cdr") {
          const f = lib.parseRos2msg(ch.schemaName, ch.schema).root.find((x) => x.name === field);
          check(f, `${panel}: ${ch.schemaName} has no field '${field}' (path ${value})`);
          if (index !== undefined) check(f.array > Number(index), `${panel}: ${value}: ${field} has ${f.array} elements`);
        } else {
          const prop = (JSON.parse(ch.schema).properties || {})[field];
          check(prop, `${panel}: ${ch.schemaName} has no property '${field}' (path ${value})`);
          if (index !== undefined) check(prop.type === "array", `${panel}: ${value}: ${field} is not an array`);
        }
      }
      checked++;
    }
  }
  console.log(`layout docs/foxglove/telemand.json: ${checked} message paths checked; not in this run: ${[...skipped]}`);
}

async function main() {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  let serverInfo = null;
  let channels = null;
  const statuses = [];
  const events = []; // messages and statuses in arrival order
  client.on("error", (e) => fail(`client error: ${e.message || e}`));
  client.on("close", (e) => {
    if (!done) fail(`server closed the connection (code ${e.code})`);
  });
  client.on("serverInfo", (i) => (serverInfo = i));
  client.on("advertise", (c) => (channels = (channels || []).concat(c)));
  client.on("status", (s) => {
    statuses.push(s);
    events.push({ kind: "status", s });
  });
  let done = false;

  await until(() => serverInfo !== null && channels !== null, "serverInfo and advertise");
  check(ws.protocol === "foxglove.websocket.v1", `negotiated subprotocol '${ws.protocol}'`);
  check(Array.isArray(serverInfo.capabilities) && serverInfo.capabilities.length === 0,
    `a read-only server advertises no capabilities, found ${JSON.stringify(serverInfo.capabilities)}`);
  check(typeof serverInfo.name === "string" && serverInfo.name.length > 0, "serverInfo.name");
  console.log(`serverInfo: name '${serverInfo.name}', ${channels.length} channels`);

  // Every channel: unique id and topic, a schema that parses, a decoder.
  const byId = new Map();
  const topics = new Set();
  for (const ch of channels) {
    check(Number.isInteger(ch.id) && !byId.has(ch.id), `channel id ${ch.id} not unique`);
    check(typeof ch.topic === "string" && ch.topic.length > 0 && !topics.has(ch.topic), `topic ${ch.topic}`);
    check(typeof ch.schemaName === "string" && ch.schemaName.length > 0, `${ch.topic}: schemaName`);
    check(typeof ch.schema === "string" && ch.schema.length > 0, `${ch.topic}: schema`);
    topics.add(ch.topic);
    byId.set(ch.id, { ch, decode: lib.channelDecoder(ch), count: 0, subId: null });
    console.log(`  channel ${ch.id} ${ch.topic} ${ch.encoding} ${ch.schemaName} (${ch.schema.length} bytes of schema)`);
  }
  checkLayout(channels);
  const sampleChannels = SAMPLE_RINGS.map((arm) => {
    const found = channels.filter((c) => c.topic.includes("sample") && c.topic.includes(arm));
    check(found.length === 1, `exactly one sample channel for ${arm}, found ${found.map((c) => c.topic)}`);
    return found[0].id;
  });

  // Subscribe to every channel (the reference client numbers the subscriptions).
  const subToChannel = new Map();
  for (const [id, entry] of byId) {
    entry.subId = client.subscribe(id);
    subToChannel.set(entry.subId, id);
  }
  const perSample = new Map(sampleChannels.map((id) => [id, { last: null, gaps: 0, n: 0, firstWall: 0, lastWall: 0 }]));
  let decodeErrors = 0;
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    events.push({ kind: "message", subscriptionId });
    const chId = subToChannel.get(subscriptionId);
    if (chId === undefined) fail(`message for subscription ${subscriptionId}, which is not ours`);
    const entry = byId.get(chId);
    entry.count++;
    let v;
    try {
      v = entry.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
    } catch (e) {
      if (decodeErrors++ < 5) console.error(`decode ${entry.ch.topic}: ${e.message}`);
      return;
    }
    if (!perSample.has(chId)) return;
    const s = perSample.get(chId);
    const stamp = lib.toBigInt(v.stamp_ns);
    check(stamp === timestamp, `${entry.ch.topic}: frame timestamp ${timestamp} != record stamp_ns ${stamp}`);
    const cycle = lib.toBigInt(v.cycle);
    if (s.last !== null) {
      // 1 kHz: the next record is the next cycle, 1 ms later.
      if (cycle !== s.last.cycle + 1n || stamp - s.last.stamp !== (cycle - s.last.cycle) * 1000000n) s.gaps++;
    } else {
      s.firstWall = Date.now();
    }
    s.lastWall = Date.now();
    const q = v.q_rad;
    check(Array.isArray(q) && q.length > 0 && q.every((x) => Number.isFinite(x) && Math.abs(x) < 2 * Math.PI),
      `${entry.ch.topic}: q_rad not plausible: ${JSON.stringify(q)}`);
    s.last = { cycle, stamp };
    s.n++;
  });

  await until(() => [...perSample.values()].every((s) => s.n >= wanted), `${wanted} messages on each sample channel`);
  check(decodeErrors === 0, `${decodeErrors} messages did not decode`);
  for (const [id, s] of perSample) {
    const wall = (s.lastWall - s.firstWall) / 1000;
    console.log(`  ${byId.get(id).ch.topic}: ${s.n} messages, ${s.gaps} gaps, ${(s.n / wall).toFixed(1)} Hz over ${wall.toFixed(2)} s (wall)`);
    check(s.gaps === 0, `${byId.get(id).ch.topic}: ${s.gaps} gaps in the cycle sequence`);
  }
  for (const [, e] of byId) console.log(`  ${e.ch.topic}: ${e.count} messages`);

  // A subscribe for a channel that does not exist gets an error status.
  const bogus = Math.max(...byId.keys()) + 1000;
  ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 4000, channelId: bogus }] }));
  await until(() => statuses.some((s) => s.level === 2 && s.message.includes(String(bogus))), "status for a missing channel");

  // Unsubscribe one sample channel. The reply to a bogus id in the same message (a warning) is
  // queued after the subscription ended; the queue is in order, so nothing for the unsubscribed
  // subscription may follow that status.
  const goneChannel = sampleChannels[0];
  const goneSub = byId.get(goneChannel).subId;
  const mark = events.length;
  ws.send(JSON.stringify({ op: "unsubscribe", subscriptionIds: [goneSub, 987654] }));
  await until(() => events.slice(mark).some((e) => e.kind === "status" && e.s.level === 1), "unsubscribe warning");
  const statusAt = mark + events.slice(mark).findIndex((e) => e.kind === "status" && e.s.level === 1);
  const other = byId.get(sampleChannels[1]).subId;
  await until(() => events.slice(statusAt).filter((e) => e.kind === "message" && e.subscriptionId === other).length >= 500,
    "500 messages on another channel after unsubscribing");
  const late = events.slice(statusAt).filter((e) => e.kind === "message" && e.subscriptionId === goneSub).length;
  check(late === 0, `${late} messages for subscription ${goneSub} after its unsubscribe was answered`);
  console.log(`unsubscribe: no message for subscription ${goneSub} after the server's answer`);
  done = true;
  ws.close();
  console.log("PASS");
  process.exit(0);
}

main().catch((e) => fail(e.stack || String(e)));
