// The topology selector page: the interspace list, the slice pair, the ranked candidates,
// the Reeb graph, the 3D surface and the whole-stack tools, over the API of
// toposlice.web.server.

import { api, ApiError } from "./api";
import {
  shortCount, statusText, stepIndex,
  type CandidateData, type CandidateList, type StackData, type StateData,
} from "./model";
import { drawPair } from "./slices";
import { drawReeb } from "./reeb";
import { View3D } from "./view3d";

interface Timings {
  /** ms from the navigation's start to this script's start, and to the first 3D frame. */
  start: number;
  firstFrameMs: number | null;
  updates: number[];
  /** Of the last change: ms to the API's answer, to the decoded mesh, to the frame. */
  breakdown: { answer: number; mesh: number; frame: number } | null;
  candidatesMs: number[];
  version: number;
  ready: boolean;
  /** The kind and vertex count of the surface on screen. */
  meshKind: string;
  meshVertices: number;
}

declare global {
  interface Window {
    __toposlice: Timings;
  }
}

const timings: Timings = { start: performance.now(), firstFrameMs: null, updates: [], breakdown: null, candidatesMs: [], version: -1, ready: false, meshKind: "", meshVertices: 0 };
window.__toposlice = timings;

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;

let stack: StackData;
let state: StateData;
let current = 0;
let list: CandidateList | null = null;
let k = 20;
let sing: number | null = null;
let busy = 0;
let queue: Promise<unknown> = Promise.resolve();
let meshVersionShown = -1;
let view: View3D;
let pendingUpdate: number | null = null;
let answerMs = 0;
let meshMs = 0;

function serial<T>(job: () => Promise<T>): Promise<T> {
  const next = queue.then(job, job);
  queue = next.catch(() => undefined);
  return next;
}

function setBusy(delta: number, what = "rebuilding…"): void {
  busy += delta;
  const s = $("status");
  s.classList.toggle("working", busy > 0);
  if (busy > 0) s.textContent = `${what} ${state ? "(" + statusText(state, stack.units) + ")" : ""}`;
  else if (state) s.textContent = statusText(state, stack.units);
}

function message(text: string, error = false): void {
  const m = $("message");
  m.textContent = text;
  m.classList.toggle("error", error);
}

function renderInterspaces(): void {
  const ol = $("interspaces");
  const items: HTMLElement[] = [];
  let amb = 0;
  stack.interspaces.forEach((it, i) => {
    const li = document.createElement("li");
    li.dataset.testid = "interspace";
    li.dataset.index = String(i);
    const rank = state.choices[i];
    const ambiguous = state.ambiguous[i];
    if (ambiguous) amb++;
    li.className = (ambiguous ? "ambiguous " : "") + (i === current ? "current" : "");
    const z = `${it.z[0].toFixed(1)}…${it.z[1].toFixed(1)}`;
    // the automatic choice's confidence in the whole stack where the server has it
    const shown = it.context_confidence ?? it.confidence;
    const conf = shown === null || shown === undefined ? "" : ` ${Math.round(100 * shown)}%`;
    li.textContent = `${String(i).padStart(3)} ${z} ${it.lower}→${it.upper} ${shortCount(it.count)} #${rank === null ? "?" : rank + 1}${conf}`;
    li.title = `interspace ${i}: ${it.lower} lower, ${it.upper} upper contours; ${it.count ?? "?"} candidates; chosen rank ${
      rank === null ? "beyond the 50 best" : rank + 1}` + (conf ? `; confidence of the automatic choice${
      it.context_confidence !== null && it.context_confidence !== undefined ? " in the whole stack" : ""}${conf}` : "")
      + (it.close_call ? "; the best two costs are close" : "")
      + (rank !== 0 && rank !== null ? "; not the top-ranked" : "");
    li.addEventListener("click", () => select(i));
    items.push(li);
  });
  ol.replaceChildren(...items);
  $("amb-count").textContent = `${amb} to check`;
}

function chosenIndex(): number {
  if (!list) return -1;
  return list.candidates.findIndex((c) => c.chosen);
}

function renderCandidates(): void {
  const ol = $("candidates");
  if (!list) {
    ol.replaceChildren();
    return;
  }
  const items = list.candidates.map((c) => {
    const li = document.createElement("li");
    li.dataset.testid = "candidate";
    li.dataset.rank = String(c.rank);
    li.className = c.chosen ? "chosen" : "";
    const head = document.createElement("div");
    head.className = "cand-head";
    head.textContent = `#${c.rank + 1}  cost ${c.cost.toFixed(3)}  ${c.singularities} singular point${c.singularities === 1 ? "" : "s"}${c.chosen ? "  (chosen)" : ""}`;
    const body = document.createElement("div");
    body.className = "cand-words";
    body.textContent = [...c.words.components, ...c.words.singular_points].join("; ");
    li.append(head, body);
    li.addEventListener("mouseenter", () => preview(c));
    li.addEventListener("mouseleave", () => preview(null));
    li.addEventListener("click", () => void choose(c.rank));
    return li;
  });
  ol.replaceChildren(...items);
  ol.dataset.interspace = String(list.interspace);
  $("cand-info").textContent = `${list.candidates.length} of ${list.total}${list.exhaustive ? "" : " (not exact)"}`;
  const sel = $<HTMLSelectElement>("sing");
  const want = ["", ...list.feasible_singularities.map(String)];
  if (sel.options.length !== want.length) {
    sel.replaceChildren(...want.map((v) => {
      const o = document.createElement("option");
      o.value = v;
      o.textContent = v === "" ? "any (objective)" : v;
      return o;
    }));
  }
  sel.value = sing === null ? "" : String(sing);
}

function preview(c: CandidateData | null): void {
  const lower = stack.slices[current];
  const upper = stack.slices[current + 1];
  const canvas = $<HTMLCanvasElement>("pair");
  if (c) {
    drawPair(canvas, lower, upper, c.components, c.places);
    return;
  }
  const chosen = list?.candidates.find((x) => x.chosen);
  drawPair(canvas, lower, upper, state.chosen[current].components, chosen ? chosen.places : []);
}

async function loadCandidates(): Promise<void> {
  const t0 = performance.now();
  const i = current;
  const got = await api.candidates(i, k, sing);
  if (i !== current) return;
  list = got;
  renderCandidates();
  preview(null);
  timings.candidatesMs.push(performance.now() - t0);
}

function select(i: number): void {
  if (i < 0 || i >= stack.interspaces.length) return;
  current = i;
  k = 20;
  sing = null;
  const it = stack.interspaces[i];
  $("pair-title").textContent = `Slice pair — interspace ${i} (z ${it.z[0].toFixed(2)} to ${it.z[1].toFixed(2)} ${stack.units})`;
  for (const li of $("interspaces").children) {
    li.classList.toggle("current", (li as HTMLElement).dataset.index === String(i));
  }
  ($("interspaces").children[i] as HTMLElement | undefined)?.scrollIntoView({ block: "nearest" });
  drawReeb($("reeb"), stack.slices, state.chosen, current, select);
  view.setSlab(it.z[0], it.z[1], true);
  void loadCandidates().catch((e) => message(String(e), true));
}

async function refreshMesh(t0: number | null): Promise<void> {
  const kind = $<HTMLSelectElement>("mesh-kind").value;
  const tm = performance.now();
  const mesh = await api.mesh(kind);
  meshMs = performance.now() - tm;
  if (mesh.version < meshVersionShown) return;
  meshVersionShown = mesh.version;
  timings.meshKind = kind;
  timings.meshVertices = mesh.positions.length / 3;
  pendingUpdate = t0;
  view.setMesh(mesh);
  const it = stack.interspaces[current];
  view.setSlab(it.z[0], it.z[1], true);
}

function applyState(s: StateData): void {
  state = s;
  timings.version = s.version;
  renderInterspaces();
  drawReeb($("reeb"), stack.slices, state.chosen, current, select);
}

async function afterChange(s: StateData, t0: number): Promise<void> {
  applyState(s);
  if (list) {
    const chosenComps = JSON.stringify(s.chosen[current].components);
    list.candidates.forEach((c) => (c.chosen = JSON.stringify(c.components) === chosenComps));
    renderCandidates();
    preview(null);
  }
  await refreshMesh(t0);
}

function choose(rank: number): Promise<void> {
  return serial(async () => {
    const t0 = performance.now();
    setBusy(1);
    try {
      const s = await api.choose(current, rank, sing);
      answerMs = performance.now() - t0;
      await afterChange(s, t0);
    } catch (e) {
      message(e instanceof Error ? e.message : String(e), true);
    } finally {
      setBusy(-1);
    }
  });
}

function wholeStack(job: () => Promise<StateData>, what: string): Promise<void> {
  return serial(async () => {
    const t0 = performance.now();
    setBusy(1, what);
    try {
      const s = await job();
      message("");
      await afterChange(s, t0);
      await loadCandidates();
    } catch (e) {
      message(e instanceof ApiError ? e.message : String(e), true);
    } finally {
      setBusy(-1);
    }
  });
}

function onKey(ev: KeyboardEvent): void {
  const t = ev.target as HTMLElement | null;
  if (t && (t.tagName === "INPUT" || t.tagName === "SELECT" || t.tagName === "TEXTAREA")) return;
  if (ev.key === "ArrowUp" || ev.key === "ArrowDown") {
    ev.preventDefault();
    select(stepIndex(current, ev.key === "ArrowUp" ? -1 : 1, stack.interspaces.length));
  } else if ((ev.key === "ArrowLeft" || ev.key === "ArrowRight") && list && list.candidates.length) {
    ev.preventDefault();
    const at = chosenIndex();
    const next = stepIndex(at < 0 ? 0 : at, ev.key === "ArrowLeft" ? -1 : 1, list.candidates.length);
    if (next !== at) void choose(list.candidates[next].rank);
  }
}

function wire(): void {
  document.addEventListener("keydown", onKey);
  $("more").addEventListener("click", () => {
    k = Math.min(k + 20, 200);
    void loadCandidates().catch((e) => message(String(e), true));
  });
  $<HTMLSelectElement>("sing").addEventListener("change", (ev) => {
    const v = (ev.target as HTMLSelectElement).value;
    sing = v === "" ? null : Number(v);
    k = 20;
    void loadCandidates().catch((e) => message(String(e), true));
  });
  $<HTMLSelectElement>("mesh-kind").addEventListener("change", () => {
    void serial(async () => {
      setBusy(1, "building…");
      try {
        meshVersionShown = -1;
        await refreshMesh(null);
      } finally {
        setBusy(-1);
      }
    });
  });
  $("save").addEventListener("click", () => {
    api.save().then((r) => message(`saved ${r.path}`), (e) => message(String(e.message ?? e), true));
  });
  $("tops").addEventListener("click", () => {
    api.topologies(5).then((r) => {
      const items = r.topologies.map((t) => {
        const li = document.createElement("li");
        li.dataset.testid = "topology";
        li.textContent = `cost ${t.cost.toFixed(3)} · ${t.components} component${t.components === 1 ? "" : "s"} · genus ${t.genus} · ${t.differs} interspace${t.differs === 1 ? "" : "s"} differ `;
        const b = document.createElement("button");
        b.textContent = "apply";
        b.addEventListener("click", () => void wholeStack(() => api.applyTopology(t.index), "applying…"));
        li.appendChild(b);
        return li;
      });
      $("top-list").replaceChildren(...items);
    }, (e) => message(String(e.message ?? e), true));
  });
  $<HTMLFormElement>("constrain").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const num = (id: string) => {
      const v = $<HTMLInputElement>(id).value.trim();
      return v === "" ? null : Number(v);
    };
    void wholeStack(() => api.constrain(num("c-comp"), num("c-genus")), "searching…");
  });
}

async function main(): Promise<void> {
  view = new View3D($("view3d"));
  view.onFrame = () => {
    if (timings.firstFrameMs === null && meshVersionShown >= 0) {
      timings.firstFrameMs = performance.now(); // since the navigation started
      timings.ready = true;
    }
    if (pendingUpdate !== null) {
      const total = performance.now() - pendingUpdate;
      timings.updates.push(total);
      timings.breakdown = { answer: answerMs, mesh: meshMs, frame: total };
      pendingUpdate = null;
    }
    $("view3d").dataset.version = String(meshVersionShown);
  };
  wire();
  const [st, s] = await Promise.all([api.stack(), api.state()]);
  stack = st;
  state = s;
  $("name").textContent = stack.name;
  document.title = `toposlice — ${stack.name}`;
  applyState(s);
  setBusy(0);
  const first = state.ambiguous.findIndex((a) => a);
  select(first >= 0 ? first : 0);
  setBusy(1, "loading the surface…");
  try {
    await refreshMesh(null);
  } finally {
    setBusy(-1);
  }
}

main().catch((e) => {
  $("status").textContent = `error: ${e instanceof Error ? e.message : String(e)}`;
});
