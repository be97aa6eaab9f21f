// Sim3 poses of the stream (world_from_keyframe: unit quaternion, translation, scale) as
// column-major 4x4 matrices, the layout three.js's Matrix4.fromArray reads.

export interface Sim3Like {
  qx?: number | null;
  qy?: number | null;
  qz?: number | null;
  qw?: number | null;
  tx?: number | null;
  ty?: number | null;
  tz?: number | null;
  scale?: number | null;
}

export function sim3ToMatrix(p: Sim3Like): number[] {
  let x = p.qx ?? 0, y = p.qy ?? 0, z = p.qz ?? 0, w = p.qw ?? 1;
  const n = Math.hypot(x, y, z, w) || 1;
  x /= n; y /= n; z /= n; w /= n;
  // A scale of 0 is an unset field: a rigid pose.
  const s = p.scale ? p.scale : 1;
  const r = [
    1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
    2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
    2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
  ];
  // Column-major: element (row, col) at col * 4 + row.
  return [
    s * r[0], s * r[3], s * r[6], 0,
    s * r[1], s * r[4], s * r[7], 0,
    s * r[2], s * r[5], s * r[8], 0,
    p.tx ?? 0, p.ty ?? 0, p.tz ?? 0, 1,
  ];
}

/** Applies a column-major 4x4 matrix to a point. */
export function transformPoint(m: number[], v: [number, number, number]): [number, number, number] {
  return [
    m[0] * v[0] + m[4] * v[1] + m[8] * v[2] + m[12],
    m[1] * v[0] + m[5] * v[1] + m[9] * v[2] + m[13],
    m[2] * v[0] + m[6] * v[1] + m[10] * v[2] + m[14],
  ];
}
