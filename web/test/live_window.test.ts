import { describe, expect, it } from 'vitest';

import { FrameWindow } from '../src/live_window';

describe('FrameWindow', () => {
  it('holds at most its limit of frames until the server tracks them', () => {
    const w = new FrameWindow(2, 2);
    expect(w.canSend(10)).toBe(true);
    w.sent(10.0);
    w.sent(10.1);
    expect(w.canSend(10.2)).toBe(false);
    w.tracked(10.0);
    expect(w.waiting).toBe(1);
    expect(w.canSend(10.2)).toBe(true);
  });

  it('takes a later frame tracked as the end of every earlier one (the server dropped them)', () => {
    const w = new FrameWindow(3, 2);
    for (const t of [1.0, 1.1, 1.2]) w.sent(t);
    w.tracked(1.1);
    expect(w.waiting).toBe(1);
  });

  it('gives up on frames never acknowledged', () => {
    const w = new FrameWindow(1, 2);
    w.sent(5);
    expect(w.canSend(6.9)).toBe(false);
    expect(w.canSend(7.1)).toBe(true);
    expect(w.waiting).toBe(0);
  });
});
