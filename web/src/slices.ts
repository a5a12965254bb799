// The slice pair: the lower slice's contours on the left, the upper slice's on the right,
// on one scale, each coloured by the component it belongs to under a candidate. Vanishing
// contours are dashed; singular points are drawn where SPEC §7 places them (e0 a ring, e1 a
// diamond), on the panel of their side.

import { colour, componentOf, vanishing, type Components, type Place, type SliceData } from "./model";

export function drawPair(canvas: HTMLCanvasElement, lower: SliceData, upper: SliceData,
                         components: Components, places: Place[]): void {
  const ctx = canvas.getContext("2d");
  if (!ctx) return;
  const dpr = window.devicePixelRatio || 1;
  const cssW = canvas.clientWidth || canvas.width;
  const cssH = canvas.clientHeight || canvas.height;
  if (canvas.width !== Math.round(cssW * dpr) || canvas.height !== Math.round(cssH * dpr)) {
    canvas.width = Math.round(cssW * dpr);
    canvas.height = Math.round(cssH * dpr);
  }
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, cssW, cssH);
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const s of [lower, upper]) {
    for (const c of s.contours) {
      for (const [x, y] of c) {
        x0 = Math.min(x0, x); x1 = Math.max(x1, x);
        y0 = Math.min(y0, y); y1 = Math.max(y1, y);
      }
    }
  }
  if (!Number.isFinite(x0)) return;
  const pad = 14, gap = 16, title = 18;
  const panelW = (cssW - 2 * pad - gap) / 2;
  const panelH = cssH - 2 * pad - title;
  const scale = Math.min(panelW / Math.max(x1 - x0, 1e-9), panelH / Math.max(y1 - y0, 1e-9));
  const comp = componentOf(components, lower.contours.length, upper.contours.length);
  const gone = vanishing(components);
  const panels: [SliceData, "lower" | "upper", number][] = [[lower, "lower", pad], [upper, "upper", pad + panelW + gap]];
  for (const [s, side, left] of panels) {
    const tx = (x: number) => left + (x - x0) * scale + (panelW - (x1 - x0) * scale) / 2;
    const ty = (y: number) => pad + title + panelH - (y - y0) * scale - (panelH - (y1 - y0) * scale) / 2;
    ctx.fillStyle = "#333";
    ctx.font = "12px system-ui, sans-serif";
    ctx.fillText(`${side}: slice ${s.index}, z = ${s.z.toFixed(2)}`, left, pad + 10);
    ctx.strokeStyle = "#ddd";
    ctx.lineWidth = 1;
    ctx.setLineDash([]);
    ctx.strokeRect(left, pad + title, panelW, panelH);
    // the other slice, faintly, for reference
    const other = side === "lower" ? upper : lower;
    ctx.strokeStyle = "rgba(0,0,0,0.12)";
    for (const c of other.contours) {
      path(ctx, c, tx, ty);
      ctx.stroke();
    }
    s.contours.forEach((c, j) => {
      const k = side === "lower" ? comp.lower[j] : comp.upper[j];
      const col = colour(k);
      const dashed = (side === "lower" ? gone.lower : gone.upper).has(j);
      ctx.setLineDash(dashed ? [5, 4] : []);
      ctx.lineWidth = 2;
      ctx.strokeStyle = col;
      ctx.fillStyle = col + "22";
      path(ctx, c, tx, ty);
      ctx.fill("evenodd");
      ctx.stroke();
      ctx.setLineDash([]);
      const [lx, ly] = c[0];
      ctx.fillStyle = col;
      ctx.font = "11px system-ui, sans-serif";
      ctx.fillText(String(j), tx(lx) + 3, ty(ly) - 3);
    });
    for (const p of places) {
      if (p.side !== side) continue;
      const px = tx(p.position[0]), py = ty(p.position[1]);
      ctx.setLineDash([]);
      ctx.lineWidth = 2;
      ctx.strokeStyle = "#000";
      ctx.fillStyle = "#fff";
      ctx.beginPath();
      if (p.kind === "e0") {
        ctx.arc(px, py, 5, 0, 2 * Math.PI);
      } else {
        ctx.moveTo(px, py - 6); ctx.lineTo(px + 6, py); ctx.lineTo(px, py + 6); ctx.lineTo(px - 6, py); ctx.closePath();
      }
      ctx.fill();
      ctx.stroke();
    }
  }
}

function path(ctx: CanvasRenderingContext2D, c: [number, number][], tx: (x: number) => number,
              ty: (y: number) => number): void {
  ctx.beginPath();
  c.forEach(([x, y], k) => (k ? ctx.lineTo(tx(x), ty(y)) : ctx.moveTo(tx(x), ty(y))));
  ctx.closePath();
}
