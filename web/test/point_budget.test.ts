import { describe, expect, it } from 'vitest';

import { PointBudget, shuffledIndices } from '../src/point_budget';

describe('shuffledIndices', () => {
  it('is a permutation, the same for the same seed', () => {
    const a = shuffledIndices(10000, 7);
    expect([...a].sort((x, y) => x - y)).toEqual([...Array(10000).keys()]);
    expect(shuffledIndices(10000, 7)).toEqual(a);
    expect(shuffledIndices(10000, 8)).not.toEqual(a);
  });

  it('spreads any prefix over the whole chunk', () => {
    const prefix = shuffledIndices(100000, 3).slice(0, 1000);
    // An even sample: each tenth of the chunk gets about a tenth of the prefix.
    const tenths = new Array(10).fill(0);
    for (const i of prefix) tenths[Math.floor(i / 10000)]++;
    for (const t of tenths) expect(t).toBeGreaterThan(60);
  });
});

describe('PointBudget', () => {
  // A renderer whose frames cost a fixed overhead plus a time per point.
  const cost = (points: number) => 4 + points * 0.002;

  it('settles where a frame takes the target time', () => {
    const budget = new PointBudget({ targetMs: 33, settleMs: 250, minPoints: 1000 });
    const total = 2_000_000;
    budget.update(cost(total), total); // the whole map, drawn once while still
    let drawn = 0;
    for (let frame = 0; frame < 30; ++frame) {
      drawn = Math.ceil(total * budget.fraction(total));
      budget.update(cost(drawn), drawn);
    }
    expect(cost(drawn)).toBeGreaterThan(33 * 0.85);
    expect(cost(drawn)).toBeLessThan(33 * 1.15);
    expect(drawn).toBeLessThan(total / 50);
  });

  it('draws everything while the map is within budget', () => {
    const budget = new PointBudget();
    expect(budget.fraction(5_000_000)).toBe(1); // nothing measured yet
    budget.update(10, 100000);
    expect(budget.fraction(100000)).toBe(1);
    expect(budget.fraction(1_000_000)).toBeLessThan(1);
  });

  it('asks for one timed frame once the map outgrows its floor, and only until it knows', () => {
    const budget = new PointBudget({ targetMs: 33, settleMs: 250, minPoints: 5000 });
    expect(budget.needsTiming(5000)).toBe(false); // a small map is drawn whole anyway
    expect(budget.needsTiming(2_000_000)).toBe(true);
    budget.update(cost(2_000_000), 2_000_000);
    expect(budget.needsTiming(2_000_000)).toBe(false);
    expect(budget.fraction(2_000_000)).toBeLessThan(1);
  });

  it('keeps its floor and ignores meaningless measurements', () => {
    const budget = new PointBudget({ targetMs: 33, settleMs: 250, minPoints: 5000 });
    budget.update(100000, 1000);
    expect(budget.points).toBe(5000);
    budget.update(0, 1000);
    budget.update(Number.NaN, 1000);
    budget.update(10, 0);
    expect(budget.points).toBe(5000);
  });
});
