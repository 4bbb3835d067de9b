// Decodes every message of an MCAP file with Foxglove's own reader stack: @mcap/core's stream
// reader (zstd and lz4 chunks through @mcap/support's handlers), @foxglove/rosmsg's ros2msg parser
// and @foxglove/rosmsg2-serialization's CDR reader. Prints {"topic": {"type", "count", "last"}} as
// JSON; exits 1 at the first record or message it cannot read.
//   node read.mjs BAG_0.mcap
import { readFileSync } from "node:fs";
import { McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

const path = process.argv[2];
const reader = new McapStreamReader({ decompressHandlers: await loadDecompressHandlers(), validateCrcs: true });
reader.append(readFileSync(path));

const schemas = new Map();
const channels = new Map();
const topics = {};
const plain = (value) => JSON.parse(JSON.stringify(value, (_, v) =>
  typeof v === "bigint" ? Number(v) : ArrayBuffer.isView(v) ? `<${v.length} bytes>` : v));

for (let record; (record = reader.nextRecord()); ) {
  if (record.type === "Schema") {
    if (record.encoding !== "ros2msg") throw new Error(`schema ${record.name}: encoding ${record.encoding}`);
    schemas.set(record.id, { name: record.name, reader: new MessageReader(parse(new TextDecoder().decode(record.data), { ros2: true })) });
  } else if (record.type === "Channel") {
    if (record.messageEncoding !== "cdr") throw new Error(`channel ${record.topic}: encoding ${record.messageEncoding}`);
    channels.set(record.id, { topic: record.topic, schema: schemas.get(record.schemaId) });
  } else if (record.type === "Message") {
    const channel = channels.get(record.channelId);
    const decoded = channel.schema.reader.readMessage(record.data);
    const entry = (topics[channel.topic] ??= { type: channel.schema.name, count: 0 });
    entry.count += 1;
    entry.last = plain(decoded);
  }
}
if (!reader.done()) throw new Error(`${path}: truncated (the stream reader expected more bytes)`);
process.stdout.write(JSON.stringify(topics) + "\n");
