import * as THREE from 'three';
import { describe, expect, it } from 'vitest';

import { DEFAULT_FRAMING, type Framing, frameMap, type TrajectoryKeyframe } from '../src/framing';

const UP = new THREE.Vector3(0, -1, 0); // SLAM's frames: y down
const FOV = 60, ASPECT = 1.6;
const options = { ...DEFAULT_FRAMING, verticalFovDeg: FOV, aspect: ASPECT };

// A deterministic generator, so that a failure can be rerun.
function random(seed: number): () => number {
  let s = seed >>> 0 || 1;
  return () => {
    s ^= s << 13;
    s >>>= 0;
    s ^= s >>> 17;
    s ^= s << 5;
    s >>>= 0;
    return s / 2 ** 32;
  };
}

// A street seen from a car driving down +z: road, pavements and two facades.
function street(n: number, seed = 1): number[] {
  const r = random(seed);
  const xyz: number[] = [];
  for (let i = 0; i < n; ++i) {
    const z = 60 * r(), side = r() < 0.5 ? -1 : 1;
    if (r() < 0.5) xyz.push(side * 7, 1.5 - 10 * r(), z); // facade, up to 10 m high
    else xyz.push(14 * r() - 7, 1.5, z); // road
  }
  return xyz;
}

function drive(from: number, to: number, keyframes = 20): TrajectoryKeyframe[] {
  return Array.from({ length: keyframes }, (_, k) => ({
    position: new THREE.Vector3(0, 0, from + ((to - from) * k) / (keyframes - 1)),
    forward: new THREE.Vector3(0, 0, Math.sign(to - from)),
  }));
}

function cameraAt(f: Framing): THREE.PerspectiveCamera {
  const camera = new THREE.PerspectiveCamera(FOV, ASPECT, f.near, f.far);
  camera.up.copy(UP);
  camera.position.copy(f.position);
  camera.lookAt(f.target);
  camera.updateMatrixWorld();
  return camera;
}

// Share of the points inside the view, and the area of their projected box as a share of it.
function coverage(f: Framing, xyz: number[]): { inside: number; area: number } {
  const camera = cameraAt(f);
  let inside = 0;
  const lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
  for (let i = 0; i < xyz.length; i += 3) {
    const p = new THREE.Vector3(xyz[i], xyz[i + 1], xyz[i + 2]).project(camera);
    if (Math.abs(p.x) > 1 || Math.abs(p.y) > 1 || p.z < -1 || p.z > 1) continue;
    inside += 1;
    lo[0] = Math.min(lo[0], p.x); lo[1] = Math.min(lo[1], p.y);
    hi[0] = Math.max(hi[0], p.x); hi[1] = Math.max(hi[1], p.y);
  }
  return { inside: inside / (xyz.length / 3), area: ((hi[0] - lo[0]) * (hi[1] - lo[1])) / 4 };
}

describe('frameMap', () => {
  it('fills the view with a street and looks down it', () => {
    const xyz = street(5000);
    const f = frameMap(Float32Array.from(xyz), drive(0, 50), UP, options)!;
    const c = coverage(f, xyz);
    expect(c.inside).toBeGreaterThan(0.95);
    expect(c.area).toBeGreaterThan(0.4);
    const look = f.target.clone().sub(f.position).normalize();
    expect(look.z).toBeGreaterThan(Math.cos(((DEFAULT_FRAMING.pitchDeg + 1) * Math.PI) / 180));
    expect(look.dot(UP)).toBeLessThan(0); // from above
  });

  it('looks the way the trajectory went', () => {
    const xyz = street(5000);
    const f = frameMap(Float32Array.from(xyz), drive(50, 0), UP, options)!;
    expect(f.target.clone().sub(f.position).z).toBeLessThan(0);
    expect(coverage(f, xyz).area).toBeGreaterThan(0.4);
  });

  it('is not pushed back by a few far outliers', () => {
    const xyz = street(5000);
    const clean = frameMap(Float32Array.from(xyz), drive(0, 50), UP, options)!;
    const r = random(9);
    const noisy = [...xyz];
    for (let i = 0; i < 50; ++i) noisy.push(2000 * r() - 1000, -500 * r(), 3000 * r()); // 1 %
    const f = frameMap(Float32Array.from(noisy), drive(0, 50), UP, options)!;
    const distance = (g: Framing) => g.position.distanceTo(g.target);
    expect(distance(f) / distance(clean)).toBeLessThan(1.15);
    expect(distance(f) / distance(clean)).toBeGreaterThan(0.87);
    expect(coverage(f, xyz).area).toBeGreaterThan(0.4);
  });

  it('frames a room circled by the camera from where its cameras looked', () => {
    const r = random(3);
    const xyz: number[] = [];
    for (let i = 0; i < 5000; ++i) xyz.push(8 * r() - 4, 2.5 * r() - 1, 6 * r() - 3);
    // An orbit: no direction of travel dominates; the cameras look at the room's middle, and
    // a little more towards +x over the circle.
    const orbit: TrajectoryKeyframe[] = Array.from({ length: 36 }, (_, k) => {
      const a = (2 * Math.PI * k) / 36;
      const position = new THREE.Vector3(5 * Math.cos(a), 0, 5 * Math.sin(a));
      return { position, forward: position.clone().negate().normalize().add(new THREE.Vector3(0.3, 0, 0)).normalize() };
    });
    const f = frameMap(Float32Array.from(xyz), orbit, UP, options)!;
    const look = f.target.clone().sub(f.position).normalize();
    expect(look.x).toBeGreaterThan(0.8);
    const c = coverage(f, xyz);
    expect(c.inside).toBeGreaterThan(0.95);
    expect(c.area).toBeGreaterThan(0.4);
  });

  it('has nothing to frame without points, and frames a map without a trajectory', () => {
    expect(frameMap(new Float32Array(0), [], UP, options)).toBeNull();
    const xyz = street(2000);
    const f = frameMap(Float32Array.from(xyz), [], UP, options)!;
    expect(coverage(f, xyz).inside).toBeGreaterThan(0.95);
  });
});
