// The selector's API (toposlice.web.server). The token travels as the cookie the first page
// load set; every call is same-origin.

import type { CandidateList, StackData, StateData } from "./model";
import { decodeMesh, type Mesh } from "./mesh";

export class ApiError extends Error {
  constructor(public status: number, message: string) {
    super(message);
  }
}

async function call<T>(method: string, path: string, body?: unknown): Promise<T> {
  const init: RequestInit = { method, credentials: "same-origin", headers: {} };
  if (body !== undefined) {
    init.body = JSON.stringify(body);
    (init.headers as Record<string, string>)["content-type"] = "application/json";
  }
  const r = await fetch(path, init);
  if (!r.ok) {
    let msg = `${r.status} ${r.statusText}`;
    try {
      const j = await r.json();
      if (j && typeof j.error === "string") msg = j.error;
    } catch {
      /* not JSON */
    }
    throw new ApiError(r.status, msg);
  }
  return (await r.json()) as T;
}

export interface Topology {
  index: number;
  cost: number;
  components: number;
  genus: number;
  differs: number;
}

export const api = {
  stack: () => call<StackData>("GET", "/api/stack"),
  state: () => call<StateData>("GET", "/api/state"),
  candidates: (i: number, k: number, s: number | null) =>
    call<CandidateList>("GET", `/api/interspaces/${i}/candidates?k=${k}` + (s === null ? "" : `&singularities=${s}`)),
  choose: (i: number, rank: number, s: number | null) =>
    call<StateData>("PUT", `/api/choices/${i}`, s === null ? { rank } : { rank, singularities: s }),
  topologies: (k: number) => call<{ topologies: Topology[] }>("GET", `/api/topologies?k=${k}`),
  applyTopology: (j: number) => call<StateData>("POST", `/api/topologies/${j}`),
  constrain: (components: number | null, genus: number | null) =>
    call<StateData>("POST", "/api/constrain", { components, genus }),
  save: () => call<{ path: string; version: number }>("POST", "/api/save"),
  async mesh(kind: string): Promise<Mesh> {
    const r = await fetch(`/api/mesh?kind=${encodeURIComponent(kind)}`, { credentials: "same-origin" });
    if (!r.ok) throw new ApiError(r.status, `mesh: ${r.status}`);
    return decodeMesh(await r.arrayBuffer());
  },
};
