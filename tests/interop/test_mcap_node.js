// Interop with the official MCAP implementation (@mcap/core, npm): it reads a recording of
// `aware sim --record` (summary, channels, schemas, message counts, CRCs, every message's JSON, the
// point clouds' bytes), and writes one of its own from the recording's records that `aware replay`
// must replay bit for bit.
// usage: node test_mcap_node.js AWARE_BINARY WORK_DIR   (exit 77: @mcap/core is not installed)
"use strict";
const fs = require("fs");
const path = require("path");
const { execFileSync } = require("child_process");

let mcap;
try {
  mcap = require("@mcap/core");
} catch (e) {
  console.log("SKIP: @mcap/core is not installed (tools/test installs it with npm into tests/interop; " +
              "the npm registry may be unreachable): " + e.message.split("\n")[0]);
  process.exit(77);
}

const [aware, work] = process.argv.slice(2);
fs.rmSync(work, { recursive: true, force: true });
fs.mkdirSync(work, { recursive: true });
const ours = path.join(work, "ours.mcap");
let failures = 0;
function check(ok, what) {
  if (!ok) {
    console.log("FAIL: " + what);
    failures++;
  }
}
function metrics(dir) { return JSON.parse(fs.readFileSync(path.join(dir, "metrics.json"), "utf8")); }

const expectedTopics = ["/imu", "/lidar/points", "/pilot/command", "/pilot/heard", "/board/tick", "/board/fault",
                        "/aware/setpoint", "/aware/odometry", "/aware/pose", "/aware/imu_odometry", "/aware/status",
                        "/aware/timing", "/truth/pose"];

async function main() {
  execFileSync(aware, ["sim", "--scene", "building", "--method", "static:500", "--seed", "1", "--duration", "3",
                       "--clock", "sim", "--fault", "lio-kick", "--out", path.join(work, "sim"), "--record", ours],
               { stdio: ["ignore", "ignore", "ignore"] });
  const bytes = fs.readFileSync(ours);

  // The indexed reader: footer, summary offsets, statistics, chunk indexes, messages with CRCs.
  const readable = {
    size: async () => BigInt(bytes.length),
    read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
  };
  const reader = await mcap.McapIndexedReader.Initialize({ readable });
  check(reader.header.library === "aware-rt", "header library " + reader.header.library);
  check(reader.statistics !== undefined, "no statistics");
  check(reader.chunkIndexes.length > 1, "chunk indexes: " + reader.chunkIndexes.length);
  check(reader.dataSectionCrc !== undefined && reader.dataSectionCrc !== 0, "no data section CRC");
  const topics = [...reader.channelsById.values()].map((c) => c.topic).sort();
  check(JSON.stringify(topics) === JSON.stringify([...expectedTopics].sort()), "topics " + topics.join(" "));
  for (const c of reader.channelsById.values()) {
    const s = reader.schemasById.get(c.schemaId);
    check(s !== undefined && s.encoding === "jsonschema", c.topic + ": no JSON schema");
    check(c.messageEncoding === "json", c.topic + ": encoding " + c.messageEncoding);
    if (s) JSON.parse(new TextDecoder().decode(s.data));  // throws if not JSON
  }
  check(reader.schemasById.get(
      [...reader.channelsById.values()].find((c) => c.topic === "/lidar/points").schemaId).name === "foxglove.PointCloud",
        "the scans are not foxglove.PointCloud");
  const counts = new Map();
  let messages = 0, points = 0, lastLog = -1n;
  const decoder = new TextDecoder();
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const topic = reader.channelsById.get(m.channelId).topic;
    counts.set(m.channelId, (counts.get(m.channelId) || 0n) + 1n);
    messages++;
    check(m.logTime >= lastLog, "messages out of log-time order");
    lastLog = m.logTime;
    const j = JSON.parse(decoder.decode(m.data));
    if (topic === "/lidar/points") {
      const raw = Buffer.from(j.data, "base64");
      check(raw.length % j.point_stride === 0 && j.fields.length === 4, "a point cloud's layout");
      points += raw.length / j.point_stride;
    }
  }
  check(BigInt(messages) === reader.statistics.messageCount,
        `read ${messages} messages, the statistics say ${reader.statistics.messageCount}`);
  for (const [id, n] of reader.statistics.channelMessageCounts) {
    check(counts.get(id) === n, `channel ${id}: read ${counts.get(id)}, the statistics say ${n}`);
  }
  check(points > 1000, "points " + points);
  let config = null;
  for await (const md of reader.readMetadata({ name: "aware.config" })) config = md.metadata;
  check(config !== null && config.get("method") === "static:500", "aware.config metadata");

  // The stream reader (the whole file in order, CRCs checked) and a copy through the official writer.
  const stream = new mcap.McapStreamReader({ validateCrcs: true });
  stream.append(bytes);
  const chunks = [];
  const out = { pos: 0n, write: async (b) => { chunks.push(Buffer.from(b)); out.pos += BigInt(b.length); },
                position: () => out.pos };
  const writer = new mcap.McapWriter({ writable: out, chunkSize: 256 * 1024 });
  const schemaIds = new Map(), channelIds = new Map();
  let streamed = 0;
  for (let r; (r = stream.nextRecord());) {
    if (r.type === "Header") await writer.start({ profile: r.profile, library: mcap.LIBRARY_IDENTIFIER });
    if (r.type === "Schema" && !schemaIds.has(r.id)) {
      schemaIds.set(r.id, await writer.registerSchema({ name: r.name, encoding: r.encoding, data: r.data }));
    }
    if (r.type === "Channel" && !channelIds.has(r.id)) {
      channelIds.set(r.id, await writer.registerChannel({ topic: r.topic, schemaId: schemaIds.get(r.schemaId),
                                                          messageEncoding: r.messageEncoding, metadata: r.metadata }));
    }
    if (r.type === "Metadata") await writer.addMetadata({ name: r.name, metadata: r.metadata });
    if (r.type === "Attachment") {
      await writer.addAttachment({ name: r.name, logTime: r.logTime, createTime: r.createTime, mediaType: r.mediaType,
                                   data: r.data });
    }
    if (r.type === "Message") {
      streamed++;
      await writer.addMessage({ channelId: channelIds.get(r.channelId), sequence: r.sequence, logTime: r.logTime,
                                publishTime: r.publishTime, data: r.data });
    }
  }
  check(stream.done(), "the stream reader did not reach the end");
  check(streamed === messages, `streamed ${streamed} messages, indexed ${messages}`);
  await writer.end();
  const theirs = path.join(work, "theirs.mcap");
  fs.writeFileSync(theirs, Buffer.concat(chunks));

  // Ours replays theirs, bit for bit.
  const rep = path.join(work, "rep");
  try {
    execFileSync(aware, ["replay", theirs, "--out", rep], { stdio: ["ignore", "ignore", "pipe"] });
  } catch (e) {
    check(false, "aware replay of the @mcap/core file exited " + e.status + ": " + String(e.stderr));
  }
  const m = metrics(rep);
  check(m.recording_complete === true, "our reader finds the @mcap/core file incomplete: " + m.recording_problem);
  check(m.recording_messages === messages, `our reader read ${m.recording_messages} of ${messages} messages`);
  check(m.replay_outputs_differ === 0 && m.replay_outputs_unmatched === 0 && m.replay_outputs_compared > 500,
        "the replay's outputs: " + JSON.stringify(m));
  check(fs.readFileSync(path.join(rep, "est.tum")).equals(fs.readFileSync(path.join(work, "sim", "est.tum"))),
        "est.tum of the replay differs from the flight's");
  console.log(`${mcap.LIBRARY_IDENTIFIER}: ${messages} messages on ${reader.channelsById.size} channels in ` +
              `${reader.chunkIndexes.length} chunks, ${points} points; its copy replayed with ` +
              `${m.replay_outputs_compared} outputs compared, ${m.replay_outputs_differ} differ`);
  process.exit(failures === 0 ? 0 : 1);
}

main().catch((e) => {
  console.log("FAIL: " + (e.stack || e));
  process.exit(1);
});
