import { describe, expect, it } from 'vitest';

import { decodeServerMessage, proto, STATE_NAMES, toNumber } from '../src/protocol';

describe('decodeServerMessage', () => {
  it('reads what the server writes', () => {
    const bytes = proto.ServerMessage.encode({
      labels: { keyframeId: 7, revision: 1, layer: proto.LabelUpdate.Layer.CRF, labels: Uint8Array.from([1, 2, 3]) },
    }).finish();
    const m = decodeServerMessage(bytes);
    expect(m.labels?.keyframeId).toBe(7);
    expect(m.labels?.layer).toBe(2);
    expect(Array.from(m.labels?.labels ?? [])).toEqual([1, 2, 3]);
    expect(m.chunk).toBeFalsy();
  });

  it('reads 64-bit counters as numbers', () => {
    const bytes = proto.ServerMessage.encode({ status: { state: 3, points: 2_500_000, framesRead: 42 } }).finish();
    const s = decodeServerMessage(bytes).status!;
    expect(toNumber(s.points)).toBe(2_500_000);
    expect(toNumber(s.framesRead)).toBe(42);
    expect(toNumber({ toNumber: () => 9 })).toBe(9); // a Long, as protobufjs gives with the long package
    expect(toNumber(undefined)).toBe(0);
  });

  it('refuses garbage', () => {
    expect(() => decodeServerMessage(Uint8Array.from([0xff, 0xff, 0xff]))).toThrow();
  });
});

describe('STATE_NAMES', () => {
  it('names every state of the protocol as the API does', () => {
    expect(STATE_NAMES).toEqual({ 0: 'unknown', 1: 'queued', 2: 'running', 3: 'done', 4: 'failed', 5: 'interrupted' });
    expect(STATE_NAMES[proto.SessionStatus.State.INTERRUPTED]).toBe('interrupted');
  });
});
