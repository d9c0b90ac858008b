#!/usr/bin/env node
// Reads an MCAP file with the MCAP project's own TypeScript readers and checks it the way an
// outside tool (Foxglove, `mcap`) would see it:
//   - McapIndexedReader over a file handle (footer, summary, chunk indexes, CRCs validated) and
//     McapStreamReader over the whole file (every record in order, chunk CRCs validated) must
//     agree with each other and with the summary's Statistics, message for message;
//   - every message decodes with its channel's schema (a protobuf FileDescriptorSet, the
//     Foxglove convention), with @bufbuild/protobuf.
// Prints a JSON summary on stdout: per-topic counts, schema names, first and last log and
// publish times, the first and last message of each topic decoded (canonical protobuf JSON;
// long strings and bytes shortened), attachments and metadata. Exits 1 on any error, with the
// reason on stderr.
//
//   node tests/mcap/read_mcap.mjs FILE.mcap
import { open } from "node:fs/promises";

import { createFileRegistry, fromBinary, toJson } from "@bufbuild/protobuf";
import { FileDescriptorSetSchema } from "@bufbuild/protobuf/wkt";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { decompress } from "fzstd";

const decompressHandlers = {
  zstd: (buffer, size) => decompress(buffer, new Uint8Array(Number(size))),
};

function fail(message) {
  process.stderr.write(`read_mcap: ${message}\n`);
  process.exit(1);
}

// FNV-1a over the message bytes: both readers must hand out the same data.
function hash(bytes) {
  let h = 0x811c9dc5;
  for (let i = 0; i < bytes.length; ++i) {
    h ^= bytes[i];
    h = Math.imul(h, 0x01000193) >>> 0;
  }
  return h;
}

function key(topic, m) {
  return `${topic}|${m.sequence}|${m.logTime}|${m.publishTime}|${m.data.length}|${hash(m.data)}`;
}

// Long strings (base64 image data) in decoded JSON become "<N chars>".
function shorten(value) {
  if (typeof value === "string") return value.length > 120 ? `<${value.length} chars>` : value;
  if (Array.isArray(value)) {
    return value.length > 20 ? [...value.slice(0, 20).map(shorten), `<${value.length} items>`] : value.map(shorten);
  }
  if (value && typeof value === "object") {
    return Object.fromEntries(Object.entries(value).map(([k, v]) => [k, shorten(v)]));
  }
  return value;
}

async function readIndexed(path) {
  const handle = await open(path, "r");
  try {
    const readable = {
      size: async () => BigInt((await handle.stat()).size),
      read: async (offset, length) => {
        const buffer = new Uint8Array(Number(length));
        let done = 0;
        while (done < buffer.length) {
          const { bytesRead } = await handle.read(buffer, done, buffer.length - done, Number(offset) + done);
          if (bytesRead === 0) throw new Error(`short read at ${offset}`);
          done += bytesRead;
        }
        return buffer;
      },
    };
    const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
    const decoders = new Map(); // schema id -> message descriptor
    for (const schema of reader.schemasById.values()) {
      if (schema.encoding !== "protobuf") throw new Error(`schema ${schema.name}: encoding '${schema.encoding}', not protobuf`);
      const registry = createFileRegistry(fromBinary(FileDescriptorSetSchema, schema.data));
      const desc = registry.getMessage(schema.name);
      if (!desc) throw new Error(`schema ${schema.id}: no message ${schema.name} in its FileDescriptorSet`);
      decoders.set(schema.id, { desc, registry });
    }
    const topics = {};
    const keys = [];
    let last = -1n;
    let decoded = 0;
    for await (const m of reader.readMessages({ validateCrcs: true })) {
      const channel = reader.channelsById.get(m.channelId);
      if (!channel) throw new Error(`message on unknown channel ${m.channelId}`);
      if (channel.messageEncoding !== "protobuf") throw new Error(`${channel.topic}: message encoding '${channel.messageEncoding}'`);
      if (m.logTime < last) throw new Error(`${channel.topic}: log times out of order`);
      last = m.logTime;
      const decoder = decoders.get(channel.schemaId);
      if (!decoder) throw new Error(`${channel.topic}: no schema ${channel.schemaId}`);
      let json;
      try {
        json = toJson(decoder.desc, fromBinary(decoder.desc, m.data), { alwaysEmitImplicit: true, registry: decoder.registry });
      } catch (error) {
        throw new Error(`${channel.topic} sequence ${m.sequence}: does not decode as ${decoder.desc.typeName}: ${error.message}`);
      }
      ++decoded;
      const schema = reader.schemasById.get(channel.schemaId);
      const t = (topics[channel.topic] ??= {
        schema: schema.name,
        message_encoding: channel.messageEncoding,
        count: 0,
        first_log_time: m.logTime.toString(),
        first_publish_time: m.publishTime.toString(),
        first: shorten(json),
      });
      ++t.count;
      t.last_log_time = m.logTime.toString();
      t.last_publish_time = m.publishTime.toString();
      t.last = shorten(json);
      keys.push(key(channel.topic, m));
    }
    const attachments = [];
    for await (const a of reader.readAttachments({ validateCrcs: true })) {
      attachments.push({ name: a.name, media_type: a.mediaType, size: a.data.length, log_time: a.logTime.toString() });
    }
    const metadata = {};
    for await (const m of reader.readMetadata()) metadata[m.name] = Object.fromEntries(m.metadata);
    const stats = reader.statistics;
    if (!stats) throw new Error("no Statistics record in the summary");
    const statistics = {
      message_count: stats.messageCount.toString(),
      schema_count: stats.schemaCount,
      channel_count: stats.channelCount,
      attachment_count: stats.attachmentCount,
      metadata_count: stats.metadataCount,
      chunk_count: stats.chunkCount,
      message_start_time: stats.messageStartTime.toString(),
      message_end_time: stats.messageEndTime.toString(),
      channel_message_counts: {},
    };
    for (const [id, count] of stats.channelMessageCounts) {
      statistics.channel_message_counts[reader.channelsById.get(id)?.topic ?? `#${id}`] = Number(count);
    }
    return {
      header: { profile: reader.header.profile, library: reader.header.library },
      topics, keys, attachments, metadata, statistics, decoded,
      chunks: reader.chunkIndexes.length,
      data_section_crc: reader.dataSectionCrc ?? 0,
    };
  } finally {
    await handle.close();
  }
}

async function readStream(path) {
  const handle = await open(path, "r");
  try {
    const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
    const channels = new Map();
    const keys = [];
    const counts = {};
    let dataEnd = false;
    const buffer = new Uint8Array(1 << 20);
    for (;;) {
      const { bytesRead } = await handle.read(buffer, 0, buffer.length, null);
      if (bytesRead === 0) break;
      reader.append(buffer.slice(0, bytesRead));
      for (let record; (record = reader.nextRecord()); ) {
        if (record.type === "Channel") channels.set(record.id, record);
        if (record.type === "DataEnd") dataEnd = true;
        if (record.type === "Message" && !dataEnd) {
          const topic = channels.get(record.channelId).topic;
          counts[topic] = (counts[topic] ?? 0) + 1;
          keys.push(key(topic, record));
        }
      }
    }
    if (!reader.done()) throw new Error("the stream reader did not reach the footer and closing magic");
    return { keys, counts };
  } finally {
    await handle.close();
  }
}

const path = process.argv[2];
if (!path || process.argv.length > 3) fail("usage: node read_mcap.mjs FILE.mcap");

let indexed, stream;
try {
  indexed = await readIndexed(path);
} catch (error) {
  fail(`${path}: indexed reader: ${error.message}`);
}
try {
  stream = await readStream(path);
} catch (error) {
  fail(`${path}: stream reader: ${error.message}`);
}

// The two readers, and the summary's statistics, must agree.
const indexedCounts = Object.fromEntries(Object.entries(indexed.topics).map(([t, v]) => [t, v.count]));
const sorted = (o) => JSON.stringify(Object.fromEntries(Object.entries(o).sort()));
if (sorted(indexedCounts) !== sorted(stream.counts)) {
  fail(`${path}: readers disagree on per-topic counts: indexed ${sorted(indexedCounts)}, stream ${sorted(stream.counts)}`);
}
const statCounts = Object.fromEntries(Object.entries(indexed.statistics.channel_message_counts).filter(([, c]) => c > 0));
if (sorted(statCounts) !== sorted(indexedCounts)) {
  fail(`${path}: Statistics ${sorted(statCounts)} disagree with the messages ${sorted(indexedCounts)}`);
}
if (Number(indexed.statistics.message_count) !== indexed.keys.length) {
  fail(`${path}: Statistics say ${indexed.statistics.message_count} messages, the readers found ${indexed.keys.length}`);
}
const a = [...indexed.keys].sort();
const b = [...stream.keys].sort();
for (let i = 0; i < a.length; ++i) {
  if (a[i] !== b[i]) fail(`${path}: readers disagree on a message: ${a[i]} vs ${b[i]}`);
}
if (indexed.keys.length > 0) {
  if (indexed.statistics.message_start_time !== Object.values(indexed.topics).map((t) => BigInt(t.first_log_time)).reduce((x, y) => (x < y ? x : y)).toString()) {
    fail(`${path}: Statistics message_start_time is not the first log time`);
  }
}

process.stdout.write(
  JSON.stringify(
    {
      file: path,
      header: indexed.header,
      messages: indexed.keys.length,
      decoded: indexed.decoded,
      chunks: indexed.chunks,
      readers_agree: true,
      statistics: indexed.statistics,
      topics: indexed.topics,
      attachments: indexed.attachments,
      metadata: indexed.metadata,
    },
    null,
    2,
  ) + "\n",
);
