// Foxglove's own WebSocket client (@foxglove/ws-protocol over the ws package) against the live
// view, as many clients as asked, in one Node process:
//
//   node clients.js PORT SPEC_JSON
//
// SPEC_JSON is a list of {"subprotocol": "...", "join": "wait" | "mid"}. A "wait" client starts
// at once and retries every 50 ms until the server is up (as Foxglove's app does); a "mid" client
// connects once every "wait" client has had messages for a second. Each subscribes to every
// channel as soon as it is advertised. When the server has closed every client, one JSON line
// per client goes to stdout: the subprotocol the server chose, messages per topic, the statuses
// it was sent, and the time of its first message (ms since the process started).
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const port = Number(process.argv[2]);
const specs = JSON.parse(process.argv[3]);
const t0 = Date.now();
const DEADLINE_MS = 120000;
const results = specs.map((spec) => ({
  subprotocol_offered: spec.subprotocol, join: spec.join, subprotocol: null,
  advertised: [], counts: {}, statuses: [], first_message_ms: null, connected_ms: null,
  attempts: 0, done: false,
}));

function finish() {
  if (!results.every((r) => r.done)) return;
  for (const r of results) process.stdout.write(JSON.stringify(r) + "\n");
  process.exit(0);
}

function start(i) {
  const r = results[i];
  r.attempts += 1;
  const ws = new WebSocket(`ws://127.0.0.1:${port}`, [r.subprotocol_offered]);
  let opened = false;
  ws.on("open", () => { opened = true; r.subprotocol = ws.protocol; r.connected_ms = Date.now() - t0; });
  ws.on("error", () => {});         // followed by close
  ws.on("close", () => {
    if (opened) { r.done = true; finish(); return; }
    if (Date.now() - t0 > DEADLINE_MS) { r.done = true; r.error = "never connected"; finish(); return; }
    setTimeout(() => start(i), 50);
  });
  const client = new FoxgloveClient({ ws });
  const topics = new Map();
  client.on("advertise", (channels) => {
    for (const ch of channels) {
      r.advertised.push(ch.topic);
      const sub = client.subscribe(ch.id);
      topics.set(sub, ch.topic);
      r.counts[ch.topic] = 0;
    }
  });
  client.on("status", (s) => r.statuses.push(s.message));
  client.on("message", ({ subscriptionId }) => {
    const topic = topics.get(subscriptionId);
    r.counts[topic] = (r.counts[topic] || 0) + 1;
    if (r.first_message_ms === null) { r.first_message_ms = Date.now() - t0; joinMid(); }
  });
  client.on("error", () => {});
}

let midStarted = false;
function joinMid() {
  if (midStarted) return;
  const waiting = results.filter((r) => r.join === "wait");
  if (!waiting.every((r) => r.first_message_ms !== null)) return;
  midStarted = true;
  setTimeout(() => results.forEach((r, i) => { if (r.join === "mid") start(i); }), 1000);
}

results.forEach((r, i) => { if (r.join === "wait") start(i); });
if (!results.some((r) => r.join === "wait")) joinMid();
setTimeout(() => {
  for (const r of results) if (!r.done) { r.done = true; r.error = "deadline"; }
  finish();
}, DEADLINE_MS + 5000);
