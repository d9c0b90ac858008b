#!/usr/bin/env node
// Connects to ttvision's Foxglove endpoint with Foxglove's own client (@foxglove/ws-protocol over
// the `ws` package), subscribes to every advertised channel, and decodes every message with its
// channel's advertised schema (a base64 FileDescriptorSet) using protobufjs, for SECONDS seconds.
// Prints a JSON summary on stdout: the serverInfo, per topic the schema, the message count and
// the first message decoded (long arrays and bytes shortened), and for foxglove.SceneUpdate the
// entities seen (id -> frame, primitives and colours). Exits 1 on any error (a message that does
// not decode, a channel without a schema, the connection failing), with the reason on stderr.
//
//   node tests/foxglove/ws_check.mjs ws://127.0.0.1:8080/foxglove SECONDS
import wsProtocol from "@foxglove/ws-protocol";
import protobuf from "protobufjs";
import "protobufjs/ext/descriptor.js";
import { WebSocket } from "ws";

const { FoxgloveClient } = wsProtocol;
const [url, secondsText] = process.argv.slice(2);
if (!url) {
  process.stderr.write("usage: node ws_check.mjs URL [SECONDS]\n");
  process.exit(2);
}
const seconds = Number(secondsText ?? 10);

function fail(message) {
  process.stderr.write(`ws_check: ${message}\n`);
  process.exit(1);
}

function shorten(value) {
  if (typeof value === "string") return value.length > 120 ? `<${value.length} chars>` : value;
  if (Array.isArray(value)) return value.length > 8 ? [...value.slice(0, 8).map(shorten), `<${value.length} items>`] : value.map(shorten);
  if (value && typeof value === "object") return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, shorten(v)]));
  return value;
}

const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
const channels = new Map(); // channel id -> {topic, schemaName, type}
const subscriptions = new Map(); // subscription id -> channel id
const topics = {}; // topic -> summary
const entities = {}; // SceneUpdate entity id -> what it was made of
let serverInfo = null;
const statuses = [];

client.on("error", (error) => fail(`connection: ${error?.message ?? error}`));
client.on("close", (event) => {
  if (!done) fail(`closed early: ${event?.code} ${event?.reason}`);
});
client.on("serverInfo", (info) => {
  serverInfo = info;
});
client.on("status", (s) => statuses.push(s));
client.on("advertise", (advertised) => {
  for (const c of advertised) {
    if (c.encoding !== "protobuf" || c.schemaEncoding !== "protobuf") fail(`${c.topic}: encoding ${c.encoding}/${c.schemaEncoding}`);
    let type;
    try {
      const root = protobuf.Root.fromDescriptor(Buffer.from(c.schema, "base64"));
      type = root.lookupType(c.schemaName);
    } catch (error) {
      fail(`${c.topic}: schema ${c.schemaName} does not load: ${error.message}`);
    }
    channels.set(c.id, { topic: c.topic, schemaName: c.schemaName, type });
    topics[c.topic] = { schema: c.schemaName, count: 0 };
    subscriptions.set(client.subscribe(c.id), c.id);
  }
});
client.on("unadvertise", (ids) => {
  for (const id of ids) channels.delete(id);
});

function colour(c) {
  return c ? [c.r, c.g, c.b, c.a].map((v) => Math.round((v ?? 0) * 100) / 100) : null;
}

client.on("message", ({ subscriptionId, timestamp, data }) => {
  const channel = channels.get(subscriptions.get(subscriptionId));
  if (!channel) fail(`a message for subscription ${subscriptionId}, which has no channel`);
  let decoded;
  try {
    decoded = channel.type.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  } catch (error) {
    fail(`${channel.topic}: a message does not decode as ${channel.schemaName}: ${error.message}`);
  }
  const summary = topics[channel.topic];
  summary.count += 1;
  summary.last_time_ns = timestamp.toString();
  if (summary.count === 1) summary.first = shorten(channel.type.toObject(decoded, { longs: String, bytes: String, defaults: false }));
  if (channel.schemaName === "foxglove.SceneUpdate") {
    for (const e of decoded.entities) {
      const seen = (entities[e.id] ??= { frames: [], count: 0 });
      seen.count += 1;
      if (!seen.frames.includes(e.frameId)) seen.frames.push(e.frameId);
      for (const kind of ["spheres", "cubes", "cylinders", "lines", "arrows"]) {
        if (e[kind]?.length) {
          seen[kind] = Math.max(seen[kind] ?? 0, e[kind].length);
          seen[`${kind}_colours`] ??= e[kind].map((p) => colour(p.color));
        }
      }
    }
  }
});

let done = false;
setTimeout(() => {
  done = true;
  if (!serverInfo) fail("no serverInfo");
  if (channels.size === 0) fail("no channel advertised");
  process.stdout.write(`${JSON.stringify({ serverInfo, topics, entities, statuses }, null, 1)}\n`);
  client.close();
  process.exit(0);
}, seconds * 1000);
