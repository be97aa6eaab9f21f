import { describe, expect, it } from 'vitest';

import { uploadQuery } from '../src/api';
import { calibrationParameter } from '../src/calibration';

describe('calibrationParameter', () => {
  it('passes presets and none through', () => {
    expect(calibrationParameter({ preset: '' })).toBeUndefined();
    expect(calibrationParameter({ preset: 'tum-fr1' })).toBe('tum-fr1');
  });
  it('writes manual intrinsics as calib.json', () => {
    const json = JSON.parse(
      calibrationParameter({ preset: 'manual', width: 320, height: 240, fx: 262.6, fy: 262.6, cx: 159.5, cy: 119.5 })!,
    );
    expect(json).toEqual({ width: 320, height: 240, fx: 262.6, fy: 262.6, cx: 159.5, cy: 119.5, distortion: [0, 0, 0, 0, 0] });
  });
  it('refuses incomplete intrinsics', () => {
    expect(() => calibrationParameter({ preset: 'manual', width: 320, height: 240, fx: 262 })).toThrow(/fy/);
  });
});

describe('uploadQuery', () => {
  it('encodes parameters and leaves out empty ones', () => {
    expect(uploadQuery({ name: 'a b.mp4', calibration: '{"fx":1}', model: '' })).toBe(
      'name=a+b.mp4&calibration=%7B%22fx%22%3A1%7D',
    );
  });
});
