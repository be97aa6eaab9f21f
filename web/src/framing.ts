// Where the camera goes so that the first view shows the map: behind the bulk of the points,
// looking down along the trajectory, as close as keeps nearly all of the bulk in view, and
// centred on it. "The bulk" is robust: points far outside the per-axis quantiles (a stray depth
// far from the street) neither move the centre nor push the camera back. Free of WebGL, so
// that it can be tested.
import * as THREE from 'three';

export interface FramingOptions {
  verticalFovDeg: number;
  aspect: number; // width / height
  quantile: number; // share of the points at each end of each axis that may lie far out
  outside: number; // share of the bulk the view may leave out on each side (sparse fringes)
  pitchDeg: number; // how far below the horizon the camera looks
  margin: number; // > 1: the bulk fills 1/margin of the view
}

export const DEFAULT_FRAMING: Omit<FramingOptions, 'verticalFovDeg' | 'aspect'> = {
  quantile: 0.02,
  outside: 0.01,
  pitchDeg: 25,
  margin: 1.08,
};

export interface Framing {
  position: THREE.Vector3;
  target: THREE.Vector3;
  near: number;
  far: number;
}

/** A keyframe of the trajectory: where its camera was and which way it looked. */
export interface TrajectoryKeyframe {
  position: THREE.Vector3;
  forward: THREE.Vector3; // the camera's +z in the world
}

/**
 * The framing of `points` (world x y z, a sample of the map) seen from behind the trajectory,
 * with `up` the world's up; null without points.
 */
export function frameMap(
  points: Float32Array,
  trajectory: TrajectoryKeyframe[],
  up: THREE.Vector3,
  options: FramingOptions,
): Framing | null {
  const bulk = robustBulk(points, options.quantile);
  if (bulk.length === 0) return null;
  const forward = viewDirection(trajectory, up, options.pitchDeg);
  const right = new THREE.Vector3().crossVectors(forward, up).normalize();
  const basis = [right, new THREE.Vector3().crossVectors(right, forward).normalize(), forward];
  const coords = basis.map((axis) => bulk.map((p) => p.dot(axis)));

  // The camera keeps its orientation and comes as close as the bulk allows, all but a share
  // `outside` of it on each side of the view. Across one image axis a camera at (c, d) (offset
  // across, depth along the view) sees a point (x, z) when |x - c| <= t (z - d); the closest d
  // over c is (A + B) / 2, with A and B the low quantiles of z - x / t and z + x / t. The
  // nearer of the two axes' depths binds; then each axis centres what it sees.
  const tanV = Math.tan((options.verticalFovDeg * Math.PI) / 360) / options.margin;
  const tans = [tanV * options.aspect, tanV];
  const depth = Math.min(
    ...tans.map((t, a) => {
      const low = (sign: number) => quantile(coords[2].map((z, i) => z + (sign * coords[a][i]) / t), options.outside);
      return (low(-1) + low(1)) / 2;
    }),
  );
  const camera = [...[0, 1].map((a) => centred(coords[a], coords[2], depth, options.outside)), depth];
  // The orbit turns about the bulk's middle in depth.
  const [near, far] = range(coords[2]);
  const middle = (near + far) / 2;
  const extent = Math.hypot(...coords.map((c) => {
    const [lo, hi] = range(c);
    return hi - lo;
  }));
  const distance = Math.max(middle - camera[2], extent * 0.05, 1e-3);

  const position = new THREE.Vector3();
  for (let a = 0; a < 2; ++a) position.addScaledVector(basis[a], camera[a]);
  position.addScaledVector(forward, middle - distance);
  return {
    target: position.clone().addScaledVector(forward, distance),
    position,
    near: Math.max(distance / 1000, 1e-4),
    far: (distance + extent) * 20,
  };
}

// The points of the bulk: within the quantile box of each world axis, widened by a quarter of
// its span, so that the bulk's own edges stay and only what lies far beyond them goes.
function robustBulk(points: Float32Array, q: number): THREE.Vector3[] {
  const n = Math.floor(points.length / 3);
  if (n === 0) return [];
  const box = [0, 1, 2].map((a) => {
    const values = Float64Array.from({ length: n }, (_, i) => points[3 * i + a]);
    const lo = quantile(values, q), hi = quantile(values, 1 - q), margin = (hi - lo) / 4;
    return [lo - margin, hi + margin];
  });
  const bulk: THREE.Vector3[] = [];
  for (let i = 0; i < n; ++i) {
    const p = new THREE.Vector3().fromArray(points, 3 * i);
    if (box.every(([lo, hi], a) => p.getComponent(a) >= lo && p.getComponent(a) <= hi)) bulk.push(p);
  }
  return bulk;
}

/**
 * The direction the camera looks: the trajectory's main direction of travel (oriented from its
 * start to its end), or where its cameras looked when it hardly travels (a turn on the spot, an
 * orbit that ends where it began), levelled and tilted `pitchDeg` below the horizon.
 */
export function viewDirection(trajectory: TrajectoryKeyframe[], up: THREE.Vector3, pitchDeg: number): THREE.Vector3 {
  const level = (v: THREE.Vector3) => v.clone().addScaledVector(up, -v.dot(up));
  let along = level(travelDirection(trajectory));
  if (along.lengthSq() < 1e-12) {
    const looked = new THREE.Vector3();
    for (const k of trajectory) looked.add(k.forward);
    along = level(looked);
  }
  if (along.lengthSq() < 1e-12) along = level(new THREE.Vector3(0, 0, 1));
  if (along.lengthSq() < 1e-12) along = level(new THREE.Vector3(1, 0, 0));
  along.normalize();
  const pitch = (pitchDeg * Math.PI) / 180;
  return along.multiplyScalar(Math.cos(pitch)).addScaledVector(up, -Math.sin(pitch)).normalize();
}

// The principal axis of the keyframe positions when they spread along one (a drive, a walk):
// zero when the trajectory is a point, or closes on itself without a dominant axis.
function travelDirection(trajectory: TrajectoryKeyframe[]): THREE.Vector3 {
  const none = new THREE.Vector3();
  if (trajectory.length < 2) return none;
  const mean = new THREE.Vector3();
  for (const k of trajectory) mean.add(k.position);
  mean.divideScalar(trajectory.length);
  const cov = [0, 0, 0, 0, 0, 0, 0, 0, 0];
  for (const k of trajectory) {
    const d = k.position.clone().sub(mean).toArray();
    for (let r = 0; r < 3; ++r) for (let c = 0; c < 3; ++c) cov[3 * r + c] += d[r] * d[c];
  }
  const m = new THREE.Matrix3().fromArray(cov);
  // Power iteration from the start-to-end chord, which also orients the axis.
  const chord = trajectory[trajectory.length - 1].position.clone().sub(trajectory[0].position);
  const axis = chord.lengthSq() > 0 ? chord.clone().normalize() : new THREE.Vector3(1, 1, 1).normalize();
  for (let i = 0; i < 50; ++i) {
    axis.applyMatrix3(m);
    const length = axis.length();
    if (length === 0) return none;
    axis.divideScalar(length);
  }
  // Dominant: most of the spread is along it (a loop spreads about equally over two axes).
  const trace = cov[0] + cov[4] + cov[8];
  const along = axis.clone().applyMatrix3(m).dot(axis);
  if (trace === 0 || along < 0.6 * trace) return none;
  if (chord.dot(axis) < 0) axis.negate();
  return axis;
}

// The offset across one image axis that centres the points seen from `depth`: as much of the
// view left of the outermost points (quantiles) on one side as on the other.
function centred(across: number[], depths: number[], depth: number, q: number): number {
  const xs: number[] = [], zs: number[] = [];
  across.forEach((x, i) => {
    if (depths[i] - depth > 1e-9) {
      xs.push(x);
      zs.push(depths[i] - depth);
    }
  });
  if (xs.length === 0) return 0;
  // Left minus right margin falls as the camera moves towards +x: bisect for zero.
  const u = new Float64Array(xs.length);
  const imbalance = (c: number) => {
    for (let i = 0; i < xs.length; ++i) u[i] = (xs[i] - c) / zs[i];
    return quantile(u, q) + quantile(u, 1 - q);
  };
  let [lo, hi] = range(xs);
  for (let i = 0; i < 30; ++i) {
    const mid = (lo + hi) / 2;
    if (imbalance(mid) > 0) lo = mid;
    else hi = mid;
  }
  return (lo + hi) / 2;
}

// The q-quantile of `values`, nearest rank, by selection (Hoare's) on a copy: O(n).
function quantile(values: ArrayLike<number>, q: number): number {
  const a = Float64Array.from(values);
  const k = Math.min(a.length - 1, Math.max(0, Math.round(q * (a.length - 1))));
  let lo = 0, hi = a.length - 1;
  while (lo < hi) {
    const pivot = a[(lo + hi) >> 1];
    let i = lo, j = hi;
    while (i <= j) {
      while (a[i] < pivot) ++i;
      while (a[j] > pivot) --j;
      if (i <= j) {
        const t = a[i];
        a[i++] = a[j];
        a[j--] = t;
      }
    }
    if (k <= j) hi = j;
    else if (k >= i) lo = i;
    else break;
  }
  return a[k];
}

function range(values: ArrayLike<number>): [number, number] {
  let lo = Infinity, hi = -Infinity;
  for (let i = 0; i < values.length; ++i) {
    lo = Math.min(lo, values[i]);
    hi = Math.max(hi, values[i]);
  }
  return [lo, hi];
}
