import { describe, expect, it } from 'vitest';

import { describeDevice, parseHealth } from '../src/health';

describe('parseHealth', () => {
  it('accepts the server health body', () => {
    const h = parseHealth({
      status: 'ok',
      version: '0.1.0',
      vulkan_device: 'llvmpipe (LLVM 15.0.6, 256 bits)',
      vulkan: { name: 'llvmpipe (LLVM 15.0.6, 256 bits)', type: 'cpu', driver: 'llvmpipe' },
    });
    expect(describeDevice(h)).toBe('llvmpipe (LLVM 15.0.6, 256 bits) — cpu');
  });

  it('explains a missing device', () => {
    const h = parseHealth({
      status: 'degraded',
      version: '0.1.0',
      vulkan_device: null,
      vulkan: { error: 'no Vulkan device found' },
    });
    expect(describeDevice(h)).toBe('no Vulkan device: no Vulkan device found');
  });

  it('rejects malformed bodies', () => {
    expect(() => parseHealth(null)).toThrow(/object/);
    expect(() => parseHealth({ version: '1' })).toThrow(/status/);
    expect(() => parseHealth({ status: 'ok', version: '1', vulkan_device: 3 })).toThrow(/vulkan_device/);
  });
});
