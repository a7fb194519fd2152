// Decode every message of MCAP files as the Foxglove app does: @mcap/core's indexed reader (zstd
// through @foxglove/wasm-zstd), each schema parsed by @foxglove/rosmsg `parse(text, {ros2: true})`,
// each message read by @foxglove/rosmsg2-serialization's MessageReader. A second pass with the
// streaming reader checks every CRC and counts the messages again.
//
// usage: node decode.mjs FILE.mcap ...   -> one JSON document on stdout:
//   {files: {path: {topics: {topic: {type, count}}, streamed, maxTrailingBytes}},
//    messages: [[topic, logTimeNs, message], ...], errors: [text, ...]}
// BigInts are written as {"$bigint": "digits"}, NaN/Infinity as {"$float": "nan"|"inf"|"-inf"},
// typed arrays as plain arrays.
import { readFile, open } from "node:fs/promises";

import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import zstd from "@foxglove/wasm-zstd";

const decompressHandlers = {
  zstd: (data, size) => zstd.decompress(data, Number(size)),
};

function plain(value) {
  if (typeof value === "bigint") {
    return { $bigint: value.toString() };
  }
  if (typeof value === "number" && !Number.isFinite(value)) {
    return { $float: Number.isNaN(value) ? "nan" : value > 0 ? "inf" : "-inf" };
  }
  if (ArrayBuffer.isView(value)) {
    return Array.from(value, plain);
  }
  if (Array.isArray(value)) {
    return value.map(plain);
  }
  if (value !== null && typeof value === "object") {
    const out = {};
    for (const [k, v] of Object.entries(value)) {
      out[k] = plain(v);
    }
    return out;
  }
  return value;
}

async function indexedPass(path, messages, errors) {
  const handle = await open(path, "r");
  const readable = {
    size: async () => BigInt((await handle.stat()).size),
    read: async (offset, length) => {
      const buf = new Uint8Array(Number(length));
      await handle.read(buf, 0, Number(length), Number(offset));
      return buf;
    },
  };
  const topics = {};
  let maxTrailingBytes = 0;
  try {
    const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
    const readers = new Map();
    for (const [id, channel] of reader.channelsById) {
      const schema = reader.schemasById.get(channel.schemaId);
      topics[channel.topic] = { type: schema.name, count: 0 };
      try {
        const definitions = parse(new TextDecoder().decode(schema.data), { ros2: true });
        readers.set(id, new MessageReader(definitions));
      } catch (err) {
        errors.push(`${path}: schema ${schema.name} (${channel.topic}): ${err.message}`);
      }
    }
    for await (const record of reader.readMessages({ validateCrcs: true })) {
      const channel = reader.channelsById.get(record.channelId);
      const msgReader = readers.get(record.channelId);
      if (msgReader === undefined) {
        continue;
      }
      try {
        const msg = msgReader.readMessage(record.data);
        maxTrailingBytes = Math.max(maxTrailingBytes, record.data.byteLength - msgReader.lastReadByteLength());
        topics[channel.topic].count += 1;
        messages.push([channel.topic, record.logTime.toString(), plain(msg)]);
      } catch (err) {
        errors.push(`${path}: ${channel.topic} message at ${record.logTime}: ${err.message}`);
      }
    }
  } finally {
    await handle.close();
  }
  return { topics, maxTrailingBytes };
}

async function streamedCount(path, errors) {
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  stream.append(await readFile(path));
  let count = 0;
  try {
    for (let record; (record = stream.nextRecord()) !== undefined; ) {
      if (record.type === "Message") {
        count += 1;
      }
    }
    if (!stream.done()) {
      errors.push(`${path}: the streaming reader stopped before the end of the file`);
    }
  } catch (err) {
    errors.push(`${path}: streaming reader: ${err.message}`);
  }
  return count;
}

async function main(paths) {
  await zstd.isLoaded;
  const out = { files: {}, messages: [], errors: [] };
  for (const path of paths) {
    try {
      const result = await indexedPass(path, out.messages, out.errors);
      result.streamed = await streamedCount(path, out.errors);
      out.files[path] = result;
    } catch (err) {
      out.errors.push(`${path}: ${err.message}`);
    }
  }
  process.stdout.write(JSON.stringify(out));
}

await main(process.argv.slice(2));
