// `telemandctl serve` under hostile and slow clients, while a normal reference client
// (@foxglove/ws-protocol FoxgloveClient) reads the sample channels.
// usage: node serve_hostile_test.js ws://127.0.0.1:PORT SERVE_PID QUEUE_BYTES
//
// Expected behaviour (docs/telemandctl.md "serve", limits): every malformed message gets a status
// (level 2 = error, protocol document) and the connection stays usable; a message over 64 KiB
// (whole or in fragments) gets a status and the close code 1009 (RFC 6455: message too big); a
// client that never reads fills only its own bounded queue (the server counts its drops, checked
// by serve_test.sh in serve's log) while the normal client keeps receiving every cycle; serve's
// anonymous memory stays bounded.
"use strict";

const crypto = require("crypto");
const fs = require("fs");
const net = require("net");
const lib = require("./serve_lib");
const { check, fail, until } = lib;
const { WebSocket, FoxgloveClient } = lib.loadModules();

const url = process.argv[2];
const servePid = Number(process.argv[3]);
const queueBytes = Number(process.argv[4]);
const port = Number(new URL(url).port);
const SUB = FoxgloveClient.SUPPORTED_SUBPROTOCOL;

function rssAnonKiB() {
  const m = /RssAnon:\s+(\d+) kB/.exec(fs.readFileSync(`/proc/${servePid}/status`, "utf8"));
  return m ? Number(m[1]) : NaN;
}

/// A ws client that records statuses, messages by subscription id, and its close code.
function rawClient() {
  const ws = new WebSocket(url, [SUB]);
  const c = { ws, statuses: [], messages: new Map(), closeCode: null, channels: null, open: false };
  ws.binaryType = "nodebuffer";
  ws.on("open", () => (c.open = true));
  ws.on("message", (data, isBinary) => {
    if (isBinary) {
      check(data[0] === 0x01, `binary opcode ${data[0]} (expected 0x01 message data)`);
      const sid = data.readUInt32LE(1);
      c.messages.set(sid, (c.messages.get(sid) || 0) + 1);
      return;
    }
    const m = JSON.parse(data.toString("utf8"));
    if (m.op === "status") c.statuses.push(m);
    if (m.op === "advertise") c.channels = m.channels;
  });
  ws.on("close", (code) => (c.closeCode = code));
  ws.on("error", () => {});
  return c;
}

/// A client that subscribes to every channel and then never reads (a raw socket, paused).
function neverReader(channelCount) {
  return new Promise((resolve, reject) => {
    const sock = net.connect(port, "127.0.0.1");
    let head = Buffer.alloc(0);
    sock.on("error", reject);
    sock.on("connect", () => {
      const key = crypto.randomBytes(16).toString("base64");
      sock.write(
        `GET / HTTP/1.1\r\nHost: 127.0.0.1:${port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n` +
          `Sec-WebSocket-Key: ${key}\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: ${SUB}\r\n\r\n`,
      );
    });
    const onData = (d) => {
      head = Buffer.concat([head, d]);
      const end = head.indexOf("\r\n\r\n");
      if (end < 0) return;
      if (!/^HTTP\/1\.1 101/.test(head.toString("latin1"))) return reject(new Error(`handshake: ${head}`));
      sock.off("data", onData);
      const subs = [];
      for (let i = 0; i < channelCount; ++i) subs.push({ id: i, channelId: i });
      const payload = Buffer.from(JSON.stringify({ op: "subscribe", subscriptions: subs }));
      // RFC 6455 5.2: FIN + text, masked (client to server), 16-bit extended length.
      const mask = crypto.randomBytes(4);
      const frame = Buffer.alloc(8 + payload.length);
      frame[0] = 0x81;
      frame[1] = 0x80 | 126;
      frame.writeUInt16BE(payload.length, 2);
      mask.copy(frame, 4);
      for (let i = 0; i < payload.length; ++i) frame[8 + i] = payload[i] ^ mask[i % 4];
      sock.write(frame);
      sock.pause(); // never reads again
      resolve(sock);
    };
    sock.on("data", onData);
  });
}

async function main() {
  // The normal client: the reference implementation, subscribed to the four sample channels.
  const ws = new WebSocket(url, [SUB]);
  const normal = new FoxgloveClient({ ws });
  let channels = null;
  normal.on("advertise", (c) => (channels = c));
  normal.on("error", (e) => fail(`normal client: ${e.message || e}`));
  await until(() => channels !== null, "advertise");
  const samples = channels.filter((c) => c.topic.includes("/sample/"));
  check(samples.length === 4, `4 sample channels, found ${samples.map((c) => c.topic)}`);
  const seen = new Map(); // subscription id -> { first, last, n } (cycle numbers)
  const decoders = new Map();
  for (const ch of samples) {
    const sid = normal.subscribe(ch.id);
    decoders.set(sid, lib.channelDecoder(ch));
    seen.set(sid, { first: null, last: null, n: 0, topic: ch.topic });
  }
  normal.on("message", ({ subscriptionId, data }) => {
    const s = seen.get(subscriptionId);
    const v = decoders.get(subscriptionId)(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
    const cycle = Number(v.cycle);
    if (s.first === null) s.first = cycle;
    s.last = cycle;
    s.n++;
  });
  await until(() => [...seen.values()].every((s) => s.n > 100), "first messages on the normal client");

  // The client that never reads, subscribed to everything.
  const slow = await neverReader(channels.length);
  const rss0 = rssAnonKiB();
  console.log(`never-reading client subscribed to ${channels.length} channels; serve RssAnon ${rss0} KiB`);

  // Malformed input on one connection: each gets an error status, the connection stays usable.
  const h = rawClient();
  await until(() => h.open && h.channels !== null, "hostile client open");
  const expectStatus = async (send, pattern, what) => {
    const before = h.statuses.length;
    send();
    await until(() => h.statuses.slice(before).some((s) => s.level === 2 && pattern.test(s.message)), what);
    console.log(`  ${what}: "${h.statuses.slice(before).find((s) => pattern.test(s.message)).message}"`);
  };
  await expectStatus(() => h.ws.send("{not json"), /bad JSON/, "bad JSON");
  await expectStatus(() => h.ws.send('{"op":"frobnicate"}'), /unknown or unsupported op "frobnicate"/, "unknown op");
  await expectStatus(() => h.ws.send("[1,2,3]"), /must be a JSON object/, "not an object");
  await expectStatus(() => h.ws.send('{"subscriptions":[]}'), /"op"/, "no op");
  await expectStatus(() => h.ws.send(Buffer.from([1, 2, 3])), /binary client messages are not supported/, "binary frame");
  await expectStatus(() => h.ws.send('{"op":"advertise","channels":[]}'), /clientPublish/, "client advertise");
  await expectStatus(() => h.ws.send('{"op":"subscribe","subscriptions":[{"id":1,"channelId":100000}]}'),
    /channel 100000 does not exist/, "subscribe to a missing channel");
  await expectStatus(() => h.ws.send('{"op":"subscribe","subscriptions":[{"id":-1,"channelId":0}]}'),
    /integer "id"/, "negative subscription id");
  await expectStatus(() => h.ws.send("[".repeat(1000) + "]".repeat(1000)), /nesting deeper/, "deep nesting");

  const big = [];
  for (let i = 0; i < 1500; ++i) big.push({ id: 20000 + i, channelId: 1 });
  await expectStatus(() => h.ws.send(JSON.stringify({ op: "subscribe", subscriptions: big })),
    /1500 subscriptions in one message, at most 1024/, "1500 subscriptions in one message (40 KiB)");

  // 10,000 subscribe ops for channel 0 on another connection: the first holds, every other is
  // refused (one subscription per channel; their statuses beyond the client's queue are
  // dropped); the connection stays open and delivers channel 0 on subscription 0 only.
  const flood = rawClient();
  await until(() => flood.open && flood.channels !== null, "flood client open");
  for (let i = 0; i < 10000; ++i) flood.ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: i, channelId: 0 }] }));
  await until(() => (flood.messages.get(0) || 0) > 10, "channel 0 after 10,000 subscribes");
  check(flood.statuses.some((s) => s.level === 2 && /already subscribed/.test(s.message)), "no 'already subscribed' status for the repeats");
  const ids = [...flood.messages.keys()];
  check(ids.every((id) => id === 0), `messages on subscription ids ${ids} (only 0 was accepted)`);
  check(flood.closeCode === null, "the flooding client was disconnected");
  console.log(`  10,000 subscribes: ${flood.statuses.length} statuses received, messages on subscription 0 only`);
  flood.ws.close();

  // A subscribe in two fragments (RFC 6455 continuation frames) is one message and works.
  const frag = JSON.stringify({ op: "subscribe", subscriptions: [{ id: 777, channelId: samples[1].id }] });
  h.ws.send(frag.slice(0, 10), { fin: false });
  h.ws.send(frag.slice(10), { fin: true });
  await until(() => (h.messages.get(777) || 0) > 10, "messages on the fragmented subscribe");
  console.log(`  fragmented subscribe: ${h.messages.get(777)} messages on subscription 777`);

  // Over 64 KiB: status, then close 1009 — in one frame, and in 4 KiB fragments on another client.
  await expectStatus(() => h.ws.send("x".repeat(100 * 1024)), /larger than 65536 bytes/, "100 KiB message");
  await until(() => h.closeCode !== null, "close after the 100 KiB message");
  check(h.closeCode === 1009, `close code ${h.closeCode} after the 100 KiB message (expected 1009)`);
  const f = rawClient();
  await until(() => f.open, "fragment client open");
  for (let i = 0; i < 20; ++i) f.ws.send("y".repeat(4096), { fin: i === 19 });
  await until(() => f.closeCode !== null, "close after 80 KiB in fragments");
  check(f.closeCode === 1009, `close code ${f.closeCode} after 80 KiB in fragments (expected 1009)`);
  console.log("  oversized: close code 1009 for one 100 KiB frame and for 20 fragments of 4 KiB");

  // Text that is not UTF-8: libwebsockets closes with 1007 (RFC 6455 7.4.1: inconsistent data).
  const u = rawClient();
  await until(() => u.open, "utf-8 client open");
  u.ws.send(Buffer.from([0x7b, 0xff, 0xfe, 0x7d]), { binary: false });
  await until(() => u.closeCode !== null, "close after invalid UTF-8");
  check(u.closeCode === 1007, `close code ${u.closeCode} after invalid UTF-8 (expected 1007)`);
  console.log("  invalid UTF-8 text: close code 1007");

  // Many clients at once: the first ones up to the cap (32 clients) connect and receive.
  const many = [];
  for (let i = 0; i < 40; ++i) many.push(rawClient());
  await until(() => many.every((c) => c.open || c.closeCode !== null) && many.filter((c) => c.open).length >= 20,
    "many clients' handshakes");
  const opened = many.filter((c) => c.open);
  opened.forEach((c, i) => c.ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 5, channelId: samples[i % 4].id }] })));
  await until(() => opened.every((c) => (c.messages.get(5) || 0) >= 100), "100 messages on each of the many clients");
  console.log(`  many clients: ${opened.length} of 40 connected (cap 32, 2 others open), each received >= 100 messages`);
  check(opened.length <= 32 - 2, `${opened.length} of 40 connected beside 2 others; the cap is 32 clients`);
  check(many.some((c) => !c.open), "all 40 connected; the cap is 32 clients");
  many.forEach((c) => c.ws.close());

  // The normal client keeps receiving every cycle while the never-reading client stalls: read
  // 6000 more cycles (6 s of the 1 kHz run) on each sample channel.
  const start = new Map([...seen].map(([k, s]) => [k, { n: s.n, last: s.last }]));
  await until(() => [...seen].every(([k, s]) => s.last - start.get(k).last >= 6000), "6000 more cycles on the normal client");
  for (const [k, s] of seen) {
    const got = s.n - start.get(k).n;
    const span = s.last - start.get(k).last;
    console.log(`  normal client ${s.topic}: ${got} messages for ${span} cycles while the slow client stalled`);
    check(got >= span / 2, `${s.topic}: only ${got} messages for ${span} cycles`);
  }
  const rss1 = rssAnonKiB();
  const grew = rss1 - rss0;
  console.log(`serve RssAnon ${rss0} -> ${rss1} KiB (+${grew}); per-client queue cap ${queueBytes / 1024} KiB`);
  // Unbounded, the slow client's queue would hold every sample message of these >= 6 s.
  check(grew < 32 * 1024, `serve's anonymous memory grew by ${grew} KiB while a client did not read`);
  slow.destroy();
  ws.close();
  await lib.sleep(300); // let serve log the closes before the test stops it
  console.log("PASS");
  process.exit(0);
}

main().catch((e) => fail(e.stack || String(e)));
