// The whole stack's Reeb graph as a contour-tree diagram (SVG): height is z, a node per
// contour, edges are the chosen components. Clicking an edge goes to its interspace.

import { colour, reebGraph, type Chosen, type SliceData } from "./model";

const SVG = "http://www.w3.org/2000/svg";

export function drawReeb(host: HTMLElement, slices: SliceData[], chosen: Chosen[], current: number,
                         go: (i: number) => void): void {
  const { nodes, edges } = reebGraph(slices, chosen);
  const w = host.clientWidth || 400;
  const h = Math.max(host.clientHeight || 260, 160);
  const xs = nodes.map((n) => n.x);
  const zs = nodes.map((n) => n.z);
  const [x0, x1] = [Math.min(...xs), Math.max(...xs)];
  const [z0, z1] = [Math.min(...zs), Math.max(...zs)];
  const pad = 12;
  const sx = (x: number) => pad + ((x - x0) / Math.max(x1 - x0, 1e-9)) * (w - 2 * pad);
  const sz = (z: number) => h - pad - ((z - z0) / Math.max(z1 - z0, 1e-9)) * (h - 2 * pad);
  const svg = document.createElementNS(SVG, "svg");
  svg.setAttribute("width", String(w));
  svg.setAttribute("height", String(h));
  svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
  if (current >= 0 && current + 1 < slices.length) {
    const band = document.createElementNS(SVG, "rect");
    const ya = sz(slices[current + 1].z), yb = sz(slices[current].z);
    band.setAttribute("x", "0");
    band.setAttribute("y", String(ya));
    band.setAttribute("width", String(w));
    band.setAttribute("height", String(Math.max(yb - ya, 2)));
    band.setAttribute("fill", "#fff3c4");
    svg.appendChild(band);
  }
  for (const e of edges) {
    const line = document.createElementNS(SVG, "line");
    line.setAttribute("x1", String(sx(e.from[0])));
    line.setAttribute("y1", String(sz(e.from[1])));
    line.setAttribute("x2", String(sx(e.to[0])));
    line.setAttribute("y2", String(sz(e.to[1])));
    line.setAttribute("stroke", e.interspace === current ? colour(e.component) : "#777");
    line.setAttribute("stroke-width", e.interspace === current ? "3" : "1.5");
    line.setAttribute("class", "reeb-edge");
    line.setAttribute("data-interspace", String(e.interspace));
    const t = document.createElementNS(SVG, "title");
    t.textContent = `interspace ${e.interspace}, component ${e.component}`;
    line.appendChild(t);
    line.addEventListener("click", () => go(e.interspace));
    svg.appendChild(line);
  }
  for (const n of nodes) {
    const c = document.createElementNS(SVG, "circle");
    c.setAttribute("cx", String(sx(n.x)));
    c.setAttribute("cy", String(sz(n.z)));
    c.setAttribute("r", "2.5");
    c.setAttribute("fill", "#222");
    const t = document.createElementNS(SVG, "title");
    t.textContent = `slice ${n.slice} (z = ${n.z.toFixed(2)}), contour ${n.contour}`;
    c.appendChild(t);
    svg.appendChild(c);
  }
  host.replaceChildren(svg);
}
