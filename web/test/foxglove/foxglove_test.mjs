// semap in Foxglove's tools, checked with their own libraries: a real `semap serve` maps a
// synthetic clip while @foxglove/ws-protocol's FoxgloveClient (over the `ws` WebSocket)
// subscribes to every channel at /api/v1/sessions/{id}/foxglove; a second client joins once the
// session is done. Every message is decoded with the @foxglove/schemas definitions, and the map
// they leave (the latest cloud per keyframe, placed by the latest transforms) must be the
// session's map.ply: the same points per keyframe, the same fused and CRF labels, and the
// keyframe poses of keyframes.txt. Then map.mcap, from the session's snapshot and from
// `semap map`, read with @mcap/core: every channel with its schema, message counts and times
// consistent with the summary, and the same map as map.ply.
// Usage: node foxglove_test.mjs PATH/TO/semap [--live-only]
//   --live-only leaves out `semap map` (the sanitizer builds: its recording is the worker's code).
import { execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

import wsProtocol from '@foxglove/ws-protocol';
import { McapIndexedReader, McapStreamReader } from '@mcap/core';
import WebSocket from 'ws';

const { FoxgloveClient } = wsProtocol; // CommonJS: its named exports are the default's

import { startServer, stopServer } from '../support/semap_server.mjs';
import { compareWithPly, foxgloveTypes, latestMap, readPly, typeFromDescriptorSet, worldPoints } from './foxglove_map.mjs';

const [semap, mode] = process.argv.slice(2);
if (!semap) throw new Error('usage: foxglove_test.mjs SEMAP');
const tmp = mkdtempSync(join(tmpdir(), 'semap-foxglove-'));
let failures = 0;
const check = (ok, what) => {
  console.log(`${ok ? 'PASS' : 'FAIL'}: ${what}`);
  if (!ok) failures += 1;
};
const types = foxgloveTypes();
const SCHEMAS = { '/semap/map': 'foxglove.PointCloud', '/tf': 'foxglove.FrameTransforms', '/semap/scene': 'foxglove.SceneUpdate',
  '/semap/keyframe/image': 'foxglove.CompressedImage', '/semap/keyframe/segmentation': 'foxglove.CompressedImage',
  '/semap/status': 'semap.Status' };

function decode(schema, bytes) {
  if (schema === 'semap.Status') return JSON.parse(new TextDecoder().decode(bytes));
  return types(schema).decode(bytes);
}

// A Foxglove client subscribed to every channel; `received` holds each decoded message in order.
function connect(url) {
  const client = new FoxgloveClient({ ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]) });
  const state = { client, channels: [], received: [], statuses: [], info: null, bySubscription: new Map(), errors: [] };
  client.on('serverInfo', (info) => (state.info = info));
  client.on('status', (s) => state.statuses.push(s));
  client.on('error', (e) => state.errors.push(String(e)));
  client.on('advertise', (channels) => {
    state.channels.push(...channels);
    for (const c of channels) state.bySubscription.set(client.subscribe(c.id), c);
  });
  client.on('message', ({ subscriptionId, timestamp, data }) => {
    const channel = state.bySubscription.get(subscriptionId);
    const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
    state.received.push({ topic: channel.topic, schema: channel.schemaName, time: timestamp, message: decode(channel.schemaName, bytes) });
  });
  return state;
}

const waitFor = async (what, test, ms) => {
  for (const start = Date.now(); Date.now() - start < ms; await new Promise((r) => setTimeout(r, 200))) if (test()) return true;
  check(false, `waited ${ms / 1000} s for ${what}`);
  return false;
};

const lastStatus = (received) => received.filter((m) => m.topic === '/semap/status').at(-1)?.message;

// keyframes.txt (TUM: t tx ty tz qx qy qz qw): is each keyframe transform one of its poses?
function posesMatch(transforms, keyframesTxt) {
  const poses = readFileSync(keyframesTxt, 'utf8').split('\n').filter((l) => l && !l.startsWith('#')).map((l) => l.trim().split(/\s+/).map(Number));
  let matched = 0, frames = 0;
  for (const [frame, t] of transforms) {
    if (!frame.startsWith('keyframe_')) continue;
    frames += 1;
    const near = poses.some(([, x, y, z, qx, qy, qz, qw]) =>
      Math.hypot(x - t.translation.x, y - t.translation.y, z - t.translation.z) < 1e-6 &&
      Math.abs(Math.abs(qx * t.rotation.x + qy * t.rotation.y + qz * t.rotation.z + qw * t.rotation.w) - 1) < 1e-6);
    if (near) matched += 1;
  }
  return { frames, matched, poses: poses.length };
}

function checkMap(where, map, ply) {
  const span = (v) => v.reduce((a, x) => Math.max(a, x), -Infinity) - v.reduce((a, x) => Math.min(a, x), Infinity);
  const extent = Math.max(span(ply.x), span(ply.y), span(ply.z));
  const r = compareWithPly(worldPoints(map), ply, extent / 2000);
  check(r.points === ply.count, `${where}: ${r.points} points, map.ply has ${ply.count}`);
  check(r.unmatched === 0, `${where}: every point is a map.ply point of its keyframe (${r.unmatched} not, worst ${r.worst.toExponential(2)} m)`);
  check(r.labelMismatches === 0, `${where}: fused and CRF labels equal map.ply's (${r.labelMismatches} differ)`);
}

async function checkMcap(where, path, ply) {
  const bytes = readFileSync(path);
  // Every record in order, CRCs checked, with the streaming reader.
  const stream = new McapStreamReader({ validateCrcs: true });
  stream.append(bytes);
  const records = [];
  for (let r; (r = stream.nextRecord()); ) records.push(r);
  check(stream.done(), `${where}: the streaming reader reads every record to the footer (${records.length} records)`);
  const reader = await McapIndexedReader.Initialize({
    readable: { size: async () => BigInt(bytes.length), read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)) },
  });
  const channels = [...reader.channelsById.values()];
  const topics = channels.map((c) => c.topic).sort();
  check(JSON.stringify(topics) === JSON.stringify(Object.keys(SCHEMAS).sort()), `${where}: channels ${topics.join(' ')}`);
  for (const c of channels) {
    const schema = reader.schemasById.get(c.schemaId);
    const ok = schema?.name === SCHEMAS[c.topic] &&
      (schema.encoding === 'jsonschema' ? !!JSON.parse(new TextDecoder().decode(schema.data)).properties : !!typeFromDescriptorSet(schema.data, schema.name));
    check(ok, `${where}: ${c.topic} has its schema ${schema?.name} (${schema?.encoding}) and it holds the type`);
  }
  const messages = [], counts = new Map();
  let ordered = true, previous = 0n;
  for await (const m of reader.readMessages()) {
    const c = reader.channelsById.get(m.channelId);
    messages.push({ topic: c.topic, schema: SCHEMAS[c.topic], time: m.logTime, message: decode(SCHEMAS[c.topic], m.data) });
    counts.set(m.channelId, (counts.get(m.channelId) ?? 0n) + 1n);
    ordered &&= m.logTime >= previous;
    previous = m.logTime;
  }
  const stats = reader.statistics;
  check(stats && stats.messageCount === BigInt(messages.length), `${where}: ${messages.length} messages, as the statistics say (${stats?.messageCount})`);
  check([...stats.channelMessageCounts].every(([id, n]) => (counts.get(id) ?? 0n) === n) && counts.size >= 5,
    `${where}: each channel's message count matches the statistics`);
  check(ordered && messages[0].time === stats.messageStartTime && messages.at(-1).time === stats.messageEndTime,
    `${where}: log times rise and span the statistics' start and end`);
  const stampsMatch = messages.every(({ message, time }) => !message.timestamp ||
    BigInt(message.timestamp.seconds) * 1000000000n + BigInt(message.timestamp.nanos) === time);
  check(stampsMatch, `${where}: every message's own timestamp is its log time`);
  check(lastStatus(messages)?.state === 'done', `${where}: the last status says done`);
  checkMap(where, latestMap(messages), ply);
}

let server;
try {
  execFileSync(semap, ['synth', '--scene', 'indoor', '--trajectory', 'loop', '-o', join(tmp, 'clip'), '--frames', '90', '--width', '320',
    '--height', '240', '-q'], { stdio: 'ignore' });
  let port;
  ({ server, port } = await startServer(semap, ['--port', '0', '--data', join(tmp, 'data'), '--no-demo']));
  const base = `http://127.0.0.1:${port}`;
  const calibration = readFileSync(join(tmp, 'clip', 'calib.json'), 'utf8');
  const upload = await fetch(`${base}/api/v1/sessions?name=clip.mp4&calibration=${encodeURIComponent(calibration)}`, {
    method: 'POST', headers: { 'Content-Type': 'video/mp4' }, body: readFileSync(join(tmp, 'clip', 'video.mp4')) });
  const { id } = await upload.json();
  check(!!id, `uploaded a clip: session ${id}`);

  const refused = await new Promise((resolve) => {
    const ws = new WebSocket(`ws://127.0.0.1:${port}/api/v1/sessions/${id}/foxglove`);
    ws.on('unexpected-response', (_req, res) => resolve(res.statusCode));
    ws.on('open', () => resolve('open'));
    ws.on('error', () => resolve('error'));
  });
  check(refused === 400, `without the foxglove.websocket.v1 subprotocol the upgrade is refused (${refused})`);

  const live = connect(`ws://127.0.0.1:${port}/api/v1/sessions/${id}/foxglove`);
  await waitFor('the session to finish on the status channel', () => ['done', 'failed'].includes(lastStatus(live.received)?.state), 300000);
  check(lastStatus(live.received)?.state === 'done', 'the status channel says done');
  check(live.info?.sessionId === id && live.info.name.startsWith('semap'), `serverInfo names the session (${live.info?.sessionId})`);
  check(live.channels.length === 6 && live.channels.every((c) => SCHEMAS[c.topic] === c.schemaName),
    `six channels advertised with their schemas (${live.channels.map((c) => c.schemaName).join(', ')})`);
  for (const c of live.channels.filter((c) => c.schemaEncoding === 'protobuf'))
    check(!!typeFromDescriptorSet(Buffer.from(c.schema, 'base64'), c.schemaName), `${c.topic}: the advertised FileDescriptorSet holds ${c.schemaName}`);
  const perTopic = Object.fromEntries(Object.keys(SCHEMAS).map((t) => [t, live.received.filter((m) => m.topic === t).length]));
  check(Object.values(perTopic).every((n) => n > 0), `messages on every channel: ${JSON.stringify(perTopic)}`);
  check(live.errors.length === 0 && live.statuses.length === 0, `no client errors or server complaints (${[...live.errors, ...live.statuses.map((s) => s.message)].join('; ')})`);

  const get = async (file) => {
    const r = await fetch(`${base}/api/v1/sessions/${id}/${file}`);
    writeFileSync(join(tmp, file), Buffer.from(await r.arrayBuffer()));
    return r.status;
  };
  check((await get('map.ply')) === 200 && (await get('keyframes.txt')) === 200 && (await get('map.mcap')) === 200,
    'the snapshot has map.ply, keyframes.txt and map.mcap');
  const ply = readPly(join(tmp, 'map.ply'));
  const liveMap = latestMap(live.received);
  checkMap('live', liveMap, ply);
  const poses = posesMatch(liveMap.transforms, join(tmp, 'keyframes.txt'));
  check(poses.frames > 1 && poses.matched === poses.frames, `live: ${poses.matched} of ${poses.frames} keyframe frames are keyframes.txt poses (${poses.poses} there)`);
  const scene = live.received.filter((m) => m.topic === '/semap/scene').at(-1).message;
  const path = scene.entities.find((e) => e.id === 'keyframe_path');
  check(path?.lines[0].points.length === liveMap.clouds.size && scene.entities.some((e) => e.id === 'camera_frustum'),
    `the scene draws the path through the ${path?.lines[0].points.length} keyframes and the camera's frustum`);
  const images = live.received.filter((m) => m.topic.startsWith('/semap/keyframe/'));
  check(images.every((m) => ['jpeg', 'png'].includes(m.message.format) && m.message.data.length > 100 && m.message.frameId.startsWith('keyframe_')),
    `${images.length} keyframe images, each jpeg or png in its keyframe's frame`);

  // A late client starts from the current map.
  const late = connect(`ws://127.0.0.1:${port}/api/v1/sessions/${id}/foxglove`);
  await waitFor('the late client to get the map', () => latestMap(late.received).clouds.size === liveMap.clouds.size && lastStatus(late.received), 30000);
  checkMap('late subscriber', latestMap(late.received), ply);
  live.client.close();
  late.client.close();

  await checkMcap('session map.mcap', join(tmp, 'map.mcap'), ply);

  // `semap map` writes the same recording.
  if (mode !== '--live-only') {
    execFileSync(semap, ['map', join(tmp, 'clip'), '-o', join(tmp, 'offline'), '--quiet'], { stdio: 'ignore' });
    await checkMcap('semap map\'s map.mcap', join(tmp, 'offline', 'map.mcap'), readPly(join(tmp, 'offline', 'map.ply')));
  }
} catch (e) {
  check(false, `no exception (${e.stack ?? e})`);
} finally {
  if (server) await stopServer(server);
  rmSync(tmp, { recursive: true, force: true });
}
console.log(failures ? `${failures} check(s) failed` : 'all checks passed');
process.exit(failures ? 1 : 0);
