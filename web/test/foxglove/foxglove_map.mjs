// Reading semap's Foxglove channels back as a map, with the schemas' own definitions
// (@foxglove/schemas) and nothing of semap: the latest cloud of each keyframe frame placed by
// the latest transforms, compared point by point with map.ply.
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join } from 'node:path';

import protobuf from 'protobufjs';
import descriptor from 'protobufjs/ext/descriptor/index.js';

const require = createRequire(import.meta.url);
const protoDir = join(dirname(require.resolve('@foxglove/schemas/package.json')), 'schemas', 'proto');

/** Message types by schema name ("foxglove.PointCloud"), from the published .proto files. */
export function foxgloveTypes() {
  const root = new protobuf.Root();
  // Imports name files from the schemas' root; Google's well-known types are protobufjs's own.
  root.resolvePath = (_origin, target) => (target.startsWith('google/') || target.startsWith('/') ? target : join(protoDir, target));
  root.loadSync(['foxglove/PointCloud.proto', 'foxglove/FrameTransforms.proto', 'foxglove/SceneUpdate.proto',
    'foxglove/CompressedImage.proto'], { keepCase: false });
  root.resolveAll();
  return (name) => root.lookupType(name);
}

/** The type a channel's advertised schema (a FileDescriptorSet) names, or null. */
export function typeFromDescriptorSet(bytes, name) {
  const set = descriptor.FileDescriptorSet.decode(bytes);
  const root = protobuf.Root.fromDescriptor(set);
  try {
    return root.lookupType(name);
  } catch {
    return null;
  }
}

const NUMERIC = { 1: ['getUint8', 1], 2: ['getInt8', 1], 3: ['getUint16', 2], 4: ['getInt16', 2], 5: ['getUint32', 4],
  6: ['getInt32', 4], 7: ['getFloat32', 4], 8: ['getFloat64', 8] };

/** A decoded foxglove.PointCloud as arrays per field. */
export function cloudFields(cloud) {
  const data = cloud.data;
  const view = new DataView(data.buffer, data.byteOffset, data.byteLength);
  const n = Math.floor(data.byteLength / cloud.pointStride);
  const out = { n };
  for (const f of cloud.fields) {
    const [getter] = NUMERIC[f.type];
    const values = new Float64Array(n);
    for (let i = 0; i < n; ++i) values[i] = view[getter](i * cloud.pointStride + f.offset, true);
    out[f.name] = values;
  }
  return out;
}

/** Rotates v by the unit quaternion q = {x, y, z, w}. */
function rotate(q, [x, y, z]) {
  const ix = q.w * x + q.y * z - q.z * y, iy = q.w * y + q.z * x - q.x * z;
  const iz = q.w * z + q.x * y - q.y * x, iw = -q.x * x - q.y * y - q.z * z;
  return [ix * q.w + iw * -q.x + iy * -q.z - iz * -q.y, iy * q.w + iw * -q.y + iz * -q.x - ix * -q.z,
    iz * q.w + iw * -q.z + ix * -q.y - iy * -q.x];
}

/**
 * The map a sequence of decoded messages leaves: {clouds: Map(frame -> cloud), transforms: Map(child -> transform)}
 * where each is the latest (messages in the order they came).
 */
export function latestMap(messages) {
  const clouds = new Map(), transforms = new Map();
  for (const { schema, message } of messages) {
    if (schema === 'foxglove.PointCloud') clouds.set(message.frameId, message);
    if (schema === 'foxglove.FrameTransforms') for (const t of message.transforms) transforms.set(t.childFrameId, t);
  }
  return { clouds, transforms };
}

/** World points of a map: x y z label crf_label keyframe, one array each. */
export function worldPoints({ clouds, transforms }) {
  const points = [];
  for (const [frame, cloud] of clouds) {
    const t = transforms.get(frame);
    if (!t) throw new Error(`no transform for ${frame}`);
    const f = cloudFields(cloud);
    const keyframe = Number(frame.replace('keyframe_', ''));
    for (let i = 0; i < f.n; ++i) {
      const [x, y, z] = rotate(t.rotation, [f.x[i], f.y[i], f.z[i]]);
      points.push([x + t.translation.x, y + t.translation.y, z + t.translation.z, f.label[i], f.crf_label[i], keyframe]);
    }
  }
  return points;
}

/** map.ply's points (binary little endian, any properties): one object of arrays per property. */
export function readPly(path) {
  const bytes = readFileSync(path);
  const end = bytes.indexOf('end_header\n') + 'end_header\n'.length;
  const header = bytes.subarray(0, end).toString('latin1').split('\n');
  const count = Number(header.find((l) => l.startsWith('element vertex')).split(' ')[2]);
  const sizes = { float: 4, uchar: 1, uint8: 1, int: 4, uint: 4, ushort: 2, short: 2, double: 8, char: 1 };
  const getters = { float: 'getFloat32', uchar: 'getUint8', uint8: 'getUint8', int: 'getInt32', uint: 'getUint32',
    ushort: 'getUint16', short: 'getInt16', double: 'getFloat64', char: 'getInt8' };
  const props = header.filter((l) => l.startsWith('property ')).map((l) => l.split(' ')).map(([, type, name]) => ({ type, name }));
  let stride = 0;
  for (const p of props) {
    p.offset = stride;
    stride += sizes[p.type];
  }
  const view = new DataView(bytes.buffer, bytes.byteOffset + end, count * stride);
  const out = { count };
  for (const p of props) {
    const values = new Float64Array(count);
    for (let i = 0; i < count; ++i) values[i] = view[getters[p.type]](i * stride + p.offset, true);
    out[p.name] = values;
  }
  return out;
}

/**
 * Compares a map's world points with map.ply's: the same count per keyframe, and each point has
 * a map.ply point of its keyframe within `tolerance` carrying the same fused and CRF labels.
 * Returns {points, unmatched, labelMismatches, worst}.
 */
export function compareWithPly(points, ply, tolerance) {
  const cell = (x) => Math.floor(x / tolerance);
  const grid = new Map();
  for (let i = 0; i < ply.count; ++i) {
    const key = `${ply.keyframe[i]}/${cell(ply.x[i])}/${cell(ply.y[i])}/${cell(ply.z[i])}`;
    if (!grid.has(key)) grid.set(key, []);
    grid.get(key).push(i);
  }
  let unmatched = 0, labelMismatches = 0, worst = 0;
  for (const [x, y, z, label, crf, keyframe] of points) {
    let best = -1, bestD = Infinity;
    for (let dx = -1; dx <= 1; ++dx)
      for (let dy = -1; dy <= 1; ++dy)
        for (let dz = -1; dz <= 1; ++dz)
          for (const i of grid.get(`${keyframe}/${cell(x) + dx}/${cell(y) + dy}/${cell(z) + dz}`) ?? []) {
            const d = Math.hypot(ply.x[i] - x, ply.y[i] - y, ply.z[i] - z);
            if (d < bestD) [best, bestD] = [i, d];
          }
    if (best < 0 || bestD > tolerance) {
      unmatched += 1;
      continue;
    }
    worst = Math.max(worst, bestD);
    if (ply.label[best] !== label || ply.crf_label[best] !== crf) labelMismatches += 1;
  }
  return { points: points.length, unmatched, labelMismatches, worst };
}
