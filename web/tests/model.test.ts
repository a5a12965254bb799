import { describe, expect, it } from "vitest";
import {
  centroid, colour, colourRGB, componentOf, reebGraph, shortCount, statusText, stepIndex, vanishing,
  type Chosen, type SliceData, type StateData,
} from "../src/model";

const square = (x: number, y: number, s: number): [number, number][] => [[x, y], [x + s, y], [x + s, y + s], [x, y + s]];

describe("componentOf", () => {
  it("maps every contour to its component", () => {
    const c = componentOf([[[0, 1], [0]], [[2], []], [[], [1]]], 3, 2);
    expect(c.lower).toEqual([0, 0, 1]);
    expect(c.upper).toEqual([0, 2]);
  });
  it("leaves contours of no component at -1 and ignores indices out of range", () => {
    const c = componentOf([[[0, 7], [5]]], 2, 1);
    expect(c.lower).toEqual([0, -1]);
    expect(c.upper).toEqual([-1]);
  });
});

describe("vanishing", () => {
  it("finds the contours with nothing on the other side", () => {
    const v = vanishing([[[0], [0]], [[1], []], [[], [1, 2]]]);
    expect([...v.lower]).toEqual([1]);
    expect([...v.upper].sort()).toEqual([1, 2]);
  });
});

describe("colours", () => {
  it("are distinct for the first 16 components and grey for none", () => {
    const seen = new Set(Array.from({ length: 16 }, (_, k) => colour(k)));
    expect(seen.size).toBe(16);
    expect(colour(16)).toBe(colour(0));
    expect(colour(-1)).toBe("#999999");
    for (const x of colourRGB(3)) expect(x).toBeGreaterThanOrEqual(0);
    expect(colourRGB(0).every((x) => x <= 1)).toBe(true);
  });
});

describe("statusText", () => {
  const base: StateData = {
    version: 1, choices: [0], chosen: [], components: 1, genus: 0, closed: true, self_intersections: 0,
    volume_mm3: 437190, vertices: 10, faces: 20, warnings: [], ambiguous: [false],
  };
  it("says closed, components, genus and cc for mm", () => {
    expect(statusText(base, "mm")).toBe("closed · 1 component · genus 0 · 437.19 cc");
  });
  it("plural components, unknown genus, other units, crossings", () => {
    const t = statusText({ ...base, components: 3, genus: null, closed: false, self_intersections: 2, volume_mm3: 2 }, "um");
    expect(t).toContain("NOT closed");
    expect(t).toContain("3 components");
    expect(t).toContain("genus ?");
    expect(t).toContain("um³");
    expect(t).toContain("2 crossing face pairs");
  });
});

describe("shortCount", () => {
  it("keeps small counts exact and shortens big ones", () => {
    expect(shortCount("275180")).toBe("275180");
    expect(shortCount("21445340716800")).toBe("2.14e13");
    expect(shortCount(null)).toBe("?");
  });
});

describe("centroid", () => {
  it("is the area centroid of either orientation", () => {
    expect(centroid(square(0, 0, 2))).toEqual([1, 1]);
    expect(centroid([...square(2, 4, 2)].reverse())).toEqual([3, 5]);
  });
  it("falls back to the vertex mean for a degenerate polygon", () => {
    expect(centroid([[0, 0], [2, 0], [4, 0]])).toEqual([2, 0]);
  });
});

describe("reebGraph", () => {
  const slices: SliceData[] = [
    { index: 0, z: 0, tree: [-1, -1], contours: [square(0, 0, 1), square(4, 0, 1)] },
    { index: 1, z: 2, tree: [-1], contours: [square(1, 0, 3)] },
    { index: 2, z: 4, tree: [-1], contours: [square(1, 0, 3)] },
  ];
  const chosen: Chosen[] = [
    { rank: 0, singularities: 1, components: [[[0, 1], [0]]] },
    { rank: 0, singularities: 0, components: [[[0], [0]]] },
  ];
  it("has a node per contour at its slice's height", () => {
    const g = reebGraph(slices, chosen);
    expect(g.nodes.map((n) => n.id)).toEqual(["0:0", "0:1", "1:0", "2:0"]);
    expect(g.nodes[2].z).toBe(2);
  });
  it("joins through a junction in the middle of the interspace, and 1-1 directly", () => {
    const g = reebGraph(slices, chosen);
    const first = g.edges.filter((e) => e.interspace === 0);
    expect(first).toHaveLength(3);
    for (const e of first) expect(e.to[1]).toBe(1);
    const second = g.edges.filter((e) => e.interspace === 1);
    expect(second).toEqual([{ interspace: 1, component: 0, from: [2.5, 2], to: [2.5, 4] }]);
  });
  it("ends a vanishing contour's edge inside the interspace", () => {
    const g = reebGraph(slices, [{ rank: 1, singularities: 2, components: [[[0], [0]], [[1], []]] }, chosen[1]]);
    const lone = g.edges.filter((e) => e.interspace === 0 && e.component === 1);
    expect(lone).toHaveLength(1);
    expect(lone[0].from).toEqual([4.5, 0]);
    expect(lone[0].to[1]).toBeGreaterThan(0);
    expect(lone[0].to[1]).toBeLessThan(2);
  });
});

describe("stepIndex", () => {
  it("clamps to the list", () => {
    expect(stepIndex(0, -1, 5)).toBe(0);
    expect(stepIndex(4, 1, 5)).toBe(4);
    expect(stepIndex(2, 1, 5)).toBe(3);
    expect(stepIndex(3, 1, 0)).toBe(0);
  });
});
