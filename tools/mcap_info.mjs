// Opens an MCAP file with Foxglove's TypeScript reader, `@mcap/core` (the
// library Foxglove reads MCAP with), through its summary index, and prints
// as JSON what `mcap info` shows: library, profile, message count, each
// channel's schema and message count, the metadata records; then reads
// every message back.
//
//   MCAP_NODE_MODULES=DIR node tools/mcap_info.mjs FILE.mcap
//
// DIR holds `@mcap/core` and `fzstd` (its zstd chunks):
//   npm install --prefix DIR @mcap/core@2.2.2 fzstd@0.1.1
import { createRequire } from "node:module";
import { readFile } from "node:fs/promises";
import path from "node:path";

const modules = process.env.MCAP_NODE_MODULES;
if (!modules || process.argv.length !== 3) {
  console.error("usage: MCAP_NODE_MODULES=DIR node tools/mcap_info.mjs FILE.mcap");
  process.exit(2);
}
const require = createRequire(path.join(path.resolve(modules), "node_modules", "index.js"));
const { McapIndexedReader } = require("@mcap/core");
const { decompress } = require("fzstd");

const bytes = await readFile(process.argv[2]);
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
};
const reader = await McapIndexedReader.Initialize({
  readable,
  decompressHandlers: { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) },
});
const stats = reader.statistics;
const channels = {};
for (const [id, channel] of reader.channelsById) {
  const schema = reader.schemasById.get(channel.schemaId);
  channels[channel.topic] = {
    messages: Number(stats.channelMessageCounts.get(id) ?? 0n),
    message_encoding: channel.messageEncoding,
    schema: schema.name,
    schema_encoding: schema.encoding,
  };
}
let read = 0;
for await (const _ of reader.readMessages()) {
  read += 1;
}
const metadata = {};
for await (const m of reader.readMetadata()) {
  metadata[m.name] = Object.fromEntries(m.metadata);
}
console.log(JSON.stringify({
  library: reader.header.library,
  profile: reader.header.profile,
  messages: Number(stats.messageCount),
  chunks: reader.chunkIndexes.length,
  channels,
  read,
  metadata,
}));
