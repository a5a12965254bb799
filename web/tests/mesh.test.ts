import { describe, expect, it } from "vitest";
import { bounds, decodeMesh, HEADER_BYTES, MeshFormatError } from "../src/mesh";

function encode(verts: number[][], faces: number[][], comps: number[], version = 3, magic = "TSM1"): ArrayBuffer {
  const v = verts.length, f = faces.length;
  const buf = new ArrayBuffer(HEADER_BYTES + 12 * v + 12 * f + 4 * v);
  const dv = new DataView(buf);
  for (let k = 0; k < 4; k++) dv.setUint8(k, magic.charCodeAt(k));
  dv.setUint32(4, version, true);
  dv.setUint32(8, v, true);
  dv.setUint32(12, f, true);
  dv.setUint32(16, new Set(comps).size, true);
  let o = HEADER_BYTES;
  for (const p of verts) for (const x of p) { dv.setFloat32(o, x, true); o += 4; }
  for (const t of faces) for (const x of t) { dv.setUint32(o, x, true); o += 4; }
  for (const c of comps) { dv.setUint32(o, c, true); o += 4; }
  return buf;
}

const tetra = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]];
const faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

describe("decodeMesh", () => {
  it("reads the layout of toposlice.web.session.encode_mesh", () => {
    const m = decodeMesh(encode(tetra, faces, [0, 0, 0, 0], 9));
    expect(m.version).toBe(9);
    expect(m.positions.length).toBe(12);
    expect(Array.from(m.indices.slice(0, 3))).toEqual([0, 2, 1]);
    expect(m.componentCount).toBe(1);
    expect(bounds(m.positions)).toEqual([[0, 0, 0], [1, 1, 1]]);
  });
  it("refuses another magic, a wrong length and an index out of range", () => {
    expect(() => decodeMesh(encode(tetra, faces, [0, 0, 0, 0], 1, "XXXX"))).toThrow(MeshFormatError);
    expect(() => decodeMesh(encode(tetra, faces, [0, 0, 0, 0]).slice(0, 40))).toThrow(/needs/);
    expect(() => decodeMesh(new ArrayBuffer(8))).toThrow(/too short/);
    expect(() => decodeMesh(encode(tetra, [[0, 1, 9]], [0, 0, 0, 0]))).toThrow(/names vertex 9/);
  });
});
