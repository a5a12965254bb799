// The binary mesh of GET /api/mesh (layout: toposlice.web.session.encode_mesh).
//
//   offset 0   4 bytes  magic "TSM1"
//   offset 4   uint32   version
//   offset 8   uint32   V vertices
//   offset 12  uint32   F faces
//   offset 16  uint32   C components
//   offset 20  float32  V x 3 positions
//   then       uint32   F x 3 indices
//   then       uint32   V component labels
// All little-endian.

export interface Mesh {
  version: number;
  positions: Float32Array;
  indices: Uint32Array;
  components: Uint32Array;
  componentCount: number;
}

export const HEADER_BYTES = 20;

export class MeshFormatError extends Error {}

export function decodeMesh(buf: ArrayBuffer): Mesh {
  if (buf.byteLength < HEADER_BYTES) throw new MeshFormatError(`mesh too short: ${buf.byteLength} bytes`);
  const head = new DataView(buf, 0, HEADER_BYTES);
  const magic = String.fromCharCode(head.getUint8(0), head.getUint8(1), head.getUint8(2), head.getUint8(3));
  if (magic !== "TSM1") throw new MeshFormatError(`not a toposlice mesh (magic ${JSON.stringify(magic)})`);
  const version = head.getUint32(4, true);
  const v = head.getUint32(8, true);
  const f = head.getUint32(12, true);
  const c = head.getUint32(16, true);
  const need = HEADER_BYTES + 12 * v + 12 * f + 4 * v;
  if (buf.byteLength !== need) throw new MeshFormatError(`mesh of ${v} vertices and ${f} faces needs ${need} bytes, got ${buf.byteLength}`);
  const positions = new Float32Array(buf, HEADER_BYTES, 3 * v);
  const indices = new Uint32Array(buf, HEADER_BYTES + 12 * v, 3 * f);
  const components = new Uint32Array(buf, HEADER_BYTES + 12 * v + 12 * f, v);
  for (let k = 0; k < indices.length; k++) {
    if (indices[k] >= v) throw new MeshFormatError(`face ${Math.floor(k / 3)} names vertex ${indices[k]} of ${v}`);
  }
  return { version, positions, indices, components, componentCount: c };
}

/** Axis-aligned bounds of the positions: [min xyz, max xyz]. */
export function bounds(positions: Float32Array): [[number, number, number], [number, number, number]] {
  const lo: [number, number, number] = [Infinity, Infinity, Infinity];
  const hi: [number, number, number] = [-Infinity, -Infinity, -Infinity];
  for (let k = 0; k < positions.length; k += 3) {
    for (let a = 0; a < 3; a++) {
      const x = positions[k + a];
      if (x < lo[a]) lo[a] = x;
      if (x > hi[a]) hi[a] = x;
    }
  }
  return [lo, hi];
}
