// The selector's data, as the API sends it, and the pure functions the views use (unit
// tested in tests/model.test.ts). Ranks are 0-based, as in the Python API; the page shows
// rank + 1.

export type Components = [number[], number[]][];

export interface SliceData {
  index: number;
  z: number;
  tree: number[];
  contours: [number, number][][];
}

export interface InterspaceData {
  index: number;
  z: [number, number];
  lower: number;
  upper: number;
  count: string | null;
  chosen_rank: number | null;
  best_costs: number[];
  close_call: boolean;
  confidence: number | null;
  /** the calibrated confidence of the automatic (whole-stack) choice here, in context */
  context_confidence?: number | null;
  ambiguous: boolean;
}

export interface StackData {
  name: string;
  units: string;
  slices: SliceData[];
  interspaces: InterspaceData[];
  save_path: string | null;
}

export interface Chosen {
  rank: number | null;
  singularities: number;
  components: Components;
}

export interface StateData {
  version: number;
  choices: (number | null)[];
  chosen: Chosen[];
  components: number;
  genus: number | null;
  closed: boolean;
  self_intersections: number;
  volume_mm3: number | null;
  vertices: number;
  faces: number;
  warnings: string[];
  ambiguous: boolean[];
}

export interface Place {
  kind: string;
  side: "lower" | "upper";
  contours: number[];
  position: [number, number, number];
}

export interface CandidateData {
  rank: number;
  cost: number;
  singularities: number;
  components: Components;
  lower_e0: number[];
  upper_e0: number[];
  places: Place[];
  words: { components: string[]; singular_points: string[] };
  chosen: boolean;
}

export interface CandidateList {
  interspace: number;
  k: number;
  singularities: number | null;
  exhaustive: boolean;
  total: string;
  feasible_singularities: number[];
  candidates: CandidateData[];
}

/** For each contour of the lower and the upper slice, the index of its component under
 * `components` (-1 when a contour is in none, which a valid candidate never has). */
export function componentOf(components: Components, nLower: number, nUpper: number): { lower: number[]; upper: number[] } {
  const lower = new Array<number>(nLower).fill(-1);
  const upper = new Array<number>(nUpper).fill(-1);
  components.forEach(([lo, up], k) => {
    for (const j of lo) if (j >= 0 && j < nLower) lower[j] = k;
    for (const j of up) if (j >= 0 && j < nUpper) upper[j] = k;
  });
  return { lower, upper };
}

/** Contours that vanish in the interspace: those of a component with nothing on the other side. */
export function vanishing(components: Components): { lower: Set<number>; upper: Set<number> } {
  const lower = new Set<number>();
  const upper = new Set<number>();
  for (const [lo, up] of components) {
    if (up.length === 0) lo.forEach((j) => lower.add(j));
    if (lo.length === 0) up.forEach((j) => upper.add(j));
  }
  return { lower, upper };
}

const PALETTE = [
  "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
  "#bcbd22", "#7f7f7f", "#393b79", "#e7969c", "#637939", "#843c39", "#5254a3", "#d6616b",
];

/** A distinct colour for component `k` (cycling after 16). */
export function colour(k: number): string {
  if (k < 0) return "#999999";
  return PALETTE[k % PALETTE.length];
}

/** `colour(k)` as 0..1 RGB, for the 3D view's vertex colours. */
export function colourRGB(k: number): [number, number, number] {
  const h = colour(k);
  return [parseInt(h.slice(1, 3), 16) / 255, parseInt(h.slice(3, 5), 16) / 255, parseInt(h.slice(5, 7), 16) / 255];
}

/** The 3D status line: closed or not, components, genus, volume. */
export function statusText(s: StateData, units: string): string {
  const parts = [s.closed ? "closed" : "NOT closed"];
  parts.push(`${s.components} component${s.components === 1 ? "" : "s"}`);
  parts.push(`genus ${s.genus === null ? "?" : s.genus}`);
  if (s.volume_mm3 !== null) {
    parts.push(units === "mm" ? `${(s.volume_mm3 / 1000).toFixed(2)} cc` : `volume ${s.volume_mm3.toPrecision(6)} ${units}³`);
  }
  if (s.self_intersections > 0) parts.push(`${s.self_intersections} crossing face pairs`);
  return parts.join(" · ");
}

/** A candidate count (a decimal string, exact) shortened for the list: "21445340716800" → "2.14e13". */
export function shortCount(count: string | null): string {
  if (count === null) return "?";
  if (count.length <= 7) return count;
  return `${count[0]}.${count.slice(1, 3)}e${count.length - 1}`;
}

export interface ReebNode {
  id: string;
  slice: number;
  contour: number;
  x: number;
  z: number;
}

export interface ReebEdge {
  interspace: number;
  component: number;
  from: [number, number];
  to: [number, number];
}

/** Area centroid of a closed polygon (its vertex mean when the area is zero). */
export function centroid(points: [number, number][]): [number, number] {
  let a = 0, cx = 0, cy = 0;
  for (let k = 0; k < points.length; k++) {
    const [x0, y0] = points[k];
    const [x1, y1] = points[(k + 1) % points.length];
    const w = x0 * y1 - x1 * y0;
    a += w;
    cx += (x0 + x1) * w;
    cy += (y0 + y1) * w;
  }
  if (Math.abs(a) < 1e-12) {
    const n = Math.max(points.length, 1);
    return [points.reduce((s, p) => s + p[0], 0) / n, points.reduce((s, p) => s + p[1], 0) / n];
  }
  return [cx / (3 * a), cy / (3 * a)];
}

/** The contour-tree diagram of the chosen topology: a node per contour at (its centroid's x,
 * its slice's z); for each interspace's component, segments from its lower contours to a
 * junction in the middle of the interspace and on to its upper contours (a vanishing contour's
 * segment ends at the junction). */
export function reebGraph(slices: SliceData[], chosen: Chosen[]): { nodes: ReebNode[]; edges: ReebEdge[] } {
  const nodes: ReebNode[] = [];
  const at = new Map<string, ReebNode>();
  for (const s of slices) {
    s.contours.forEach((c, j) => {
      const n = { id: `${s.index}:${j}`, slice: s.index, contour: j, x: centroid(c)[0], z: s.z };
      nodes.push(n);
      at.set(n.id, n);
    });
  }
  const edges: ReebEdge[] = [];
  chosen.forEach((ch, i) => {
    const lo = slices[i];
    const up = slices[i + 1];
    if (!lo || !up) return;
    ch.components.forEach(([a, b], k) => {
      const ends = [...a.map((j) => at.get(`${lo.index}:${j}`)), ...b.map((j) => at.get(`${up.index}:${j}`))]
        .filter((n): n is ReebNode => n !== undefined);
      if (ends.length === 0) return;
      const jx = ends.reduce((s, n) => s + n.x, 0) / ends.length;
      const jz = a.length && b.length ? (lo.z + up.z) / 2 : a.length ? lo.z + 0.5 * (up.z - lo.z) : up.z - 0.5 * (up.z - lo.z);
      if (a.length === 1 && b.length === 1) {
        const p = at.get(`${lo.index}:${a[0]}`)!;
        const q = at.get(`${up.index}:${b[0]}`)!;
        edges.push({ interspace: i, component: k, from: [p.x, p.z], to: [q.x, q.z] });
        return;
      }
      for (const n of ends) edges.push({ interspace: i, component: k, from: [n.x, n.z], to: [jx, jz] });
    });
  });
  return { nodes, edges };
}

/** The index to move to from `current` by `step` within `0..n-1`, clamped. */
export function stepIndex(current: number, step: number, n: number): number {
  if (n <= 0) return 0;
  return Math.min(n - 1, Math.max(0, current + step));
}
