"""The selector end to end, in a real headless Chromium (Playwright with the system's browser):
load Lt Lung, move to an ambiguous interspace, choose another candidate, see the state and the
3D status change, save, and replay the file with ``toposlice reconstruct --topology``."""

import json
import re
import subprocess
import sys

import pytest

pytest.importorskip("starlette")
pytest.importorskip("playwright")

import toposlice  # noqa: E402
from toposlice.web.server import STATIC  # noqa: E402
from toposlice.web.session import SelectorSession  # noqa: E402

from conftest import shared_file  # noqa: E402
from selector_browser import browser, chromium_binary, served, wait_ready, wait_updates  # noqa: E402

pytestmark = [
    pytest.mark.skipif(chromium_binary() is None, reason="no Chromium on this machine (apt-get install chromium; "
                       ".ci/run installs it)"),
    pytest.mark.skipif(not (STATIC / "index.html").exists(), reason="the selector's page is not built (make build)"),
]

RS = ("rtstruct", "dicompyler-breast-rtss.dcm")


@pytest.fixture(scope="module")
def lung(tmp_path_factory):
    path = shared_file(*RS)
    st = toposlice.load(path, structure="Lt Lung")
    save = tmp_path_factory.mktemp("e2e") / "lung.topology.json"
    return path, st, SelectorSession(st, save_path=save)


@pytest.fixture(scope="module")
def page(lung):
    _, _, session = lung
    with served(session) as url, browser() as b:
        pg = b.new_page(viewport={"width": 1500, "height": 900})
        problems = []
        pg.on("pageerror", lambda e: problems.append(f"page error: {e}"))
        pg.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
        pg.goto(url)
        wait_ready(pg)
        pg.problems = problems
        yield pg


def api(page, path):
    return page.evaluate("(p) => fetch(p).then(r => r.json())", path)


def test_the_page_loads_every_view(page, lung):
    _, st, _ = lung
    assert page.url.endswith("/") and "token" not in page.url  # the token left the address bar
    assert page.locator("[data-testid=interspace]").count() == len(st.interspaces)
    assert page.locator("[data-testid=candidate]").count() >= 1
    assert page.locator("[data-testid=view3d] canvas").count() == 1
    assert page.locator("[data-testid=reeb] svg line").count() > 0
    status = page.locator("[data-testid=status]").inner_text()
    auto = toposlice.reconstruct(st)
    n = auto.report.components
    assert f"{n} component{'' if n == 1 else 's'}" in status and f"genus {auto.report.genus}" in status
    # the 3D canvas really drew something (WebGL, not a blank canvas)
    drawn = page.evaluate("""() => {
        const c = document.querySelector('[data-testid=view3d] canvas');
        const g = c.getContext('webgl2') || c.getContext('webgl');
        const px = new Uint8Array(4 * 64 * 64);
        g.readPixels(Math.floor(c.width / 2) - 32, Math.floor(c.height / 2) - 32, 64, 64, g.RGBA, g.UNSIGNED_BYTE, px);
        let other = 0;
        for (let k = 0; k < px.length; k += 4) if (Math.abs(px[k] - 247) > 8 || Math.abs(px[k + 2] - 247) > 8) other++;
        return other;
    }""")
    assert drawn > 100
    assert not [p for p in page.problems if "Content Security Policy" in p or "page error" in p], page.problems


def test_choose_another_candidate_save_and_replay(page, lung, tmp_path):
    path, st, session = lung
    amb = page.locator("[data-testid=interspace].ambiguous")
    assert amb.count() > 0
    target = amb.nth(0)
    i = int(target.get_attribute("data-index"))
    target.click()
    page.wait_for_function("(i) => document.querySelector('[data-testid=interspace].current').dataset.index == i",
                           arg=str(i))
    page.wait_for_selector("[data-testid=candidate]")
    before = api(page, "/api/state")
    status_before = page.locator("[data-testid=status]").inner_text()
    cands = page.locator("[data-testid=candidate]")
    assert cands.count() >= 2
    other = next(k for k in range(cands.count()) if "chosen" not in (cands.nth(k).get_attribute("class") or ""))
    rank = int(cands.nth(other).get_attribute("data-rank"))
    n = page.evaluate("() => window.__toposlice.updates.length")
    cands.nth(other).click()
    wait_updates(page, n + 1)
    after = api(page, "/api/state")
    assert after["version"] == before["version"] + 1
    assert after["choices"][i] == rank and before["choices"][i] != rank
    assert page.locator("[data-testid=candidate].chosen").get_attribute("data-rank") == str(rank)
    status = page.locator("[data-testid=status]").inner_text()
    assert f"genus {after['genus']}" in status and f"{after['components']} component" in status
    assert status != status_before  # the volume (at least) changed
    assert page.locator("[data-testid=view3d]").get_attribute("data-version") == str(after["version"])

    page.locator("[data-testid=save]").click()
    page.wait_for_function("() => document.querySelector('[data-testid=message]').textContent.startsWith('saved')")
    saved = session.save_path
    doc = json.loads(saved.read_text())
    assert doc["format"] == "toposlice-topology" and len(doc["interspaces"]) == len(st.interspaces)

    out = tmp_path / "replay.stl"
    r = subprocess.run([sys.executable, "-m", "toposlice", "reconstruct", str(path), "--structure", "Lt Lung",
                        "--topology", str(saved), "-o", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    m = re.search(r"(\d+) vertices, (\d+) faces.*?(\d+) component\(s\)[^;]*?, genus (\d+); volume ([0-9.e+]+)", r.stdout)
    assert m, r.stdout
    mine = session.reconstruction
    assert (int(m[1]), int(m[2])) == (len(mine.vertices), len(mine.faces))
    assert (int(m[3]), int(m[4])) == (after["components"], after["genus"])
    assert float(m[5]) == pytest.approx(after["volume_mm3"], rel=1e-5)


def test_keyboard_moves_between_interspaces_and_candidates(page):
    cur = int(page.locator("[data-testid=interspace].current").get_attribute("data-index"))
    page.locator("body").press("ArrowDown")
    page.wait_for_function("(i) => document.querySelector('[data-testid=interspace].current').dataset.index == i",
                           arg=str(cur + 1))
    page.locator("body").press("ArrowUp")
    page.wait_for_function("(i) => document.querySelector('[data-testid=interspace].current').dataset.index == i",
                           arg=str(cur))
    # the list of this interspace (not the one before it) is drawn
    page.wait_for_function("(i) => document.querySelector('[data-testid=candidates]').dataset.interspace == i",
                           arg=str(cur))
    page.wait_for_selector("[data-testid=candidate].chosen")
    chosen = int(page.locator("[data-testid=candidate].chosen").get_attribute("data-rank"))
    count = page.locator("[data-testid=candidate]").count()
    key, want = ("ArrowLeft", chosen - 1) if chosen > 0 else ("ArrowRight", chosen + 1)
    if want >= count:
        pytest.skip("this interspace has a single candidate")
    n = page.evaluate("() => window.__toposlice.updates.length")
    page.locator("body").press(key)
    wait_updates(page, n + 1)
    assert api(page, "/api/state")["choices"][cur] == want


def test_an_impossible_constraint_shows_the_engines_message(page, lung):
    _, st, _ = lung
    v = api(page, "/api/state")["version"]
    page.fill("#c-comp", "1")
    page.fill("#c-genus", "400")
    page.locator("[data-testid=constrain] button").click()
    page.wait_for_function("() => document.querySelector('[data-testid=message]').classList.contains('error')",
                           timeout=120000)
    msg = page.locator("[data-testid=message]").inner_text()
    with pytest.raises(toposlice.InfeasibleConstraintError) as e:
        st.best_topology(components=1, genus=400)
    assert msg == str(e.value)
    assert api(page, "/api/state")["version"] == v


def test_switching_between_the_smoothed_and_the_initial_mesh(page, lung):
    _, _, session = lung
    page.wait_for_function("() => window.__toposlice.meshKind === 'smoothed'")
    smoothed = page.evaluate("() => window.__toposlice.meshVertices")
    assert smoothed == len(session.reconstruction.vertices)
    page.select_option("[data-testid=mesh-kind]", "initial")
    page.wait_for_function("() => window.__toposlice.meshKind === 'initial'", timeout=120000)
    initial = page.evaluate("() => window.__toposlice.meshVertices")
    assert initial == len(session.mesh("initial")[0]) and initial < smoothed
    page.wait_for_function("() => !document.querySelector('[data-testid=status]').classList.contains('working')")
    page.select_option("[data-testid=mesh-kind]", "smoothed")
    page.wait_for_function("() => window.__toposlice.meshKind === 'smoothed'")


def test_clicking_a_reeb_graph_edge_goes_to_its_interspace(page):
    cur = page.locator("[data-testid=interspace].current").get_attribute("data-index")
    edge = page.locator(f"[data-testid=reeb] line.reeb-edge:not([data-interspace='{cur}'])").nth(0)
    target = edge.get_attribute("data-interspace")
    edge.dispatch_event("click")
    page.wait_for_function("(i) => document.querySelector('[data-testid=interspace].current').dataset.index == i",
                           arg=target)
    assert page.locator("#pair-title").inner_text().startswith(f"Slice pair — interspace {target} ")


def test_a_whole_stack_topology_can_be_applied(page, lung):
    _, st, _ = lung
    page.locator("[data-testid=topologies]").click()
    page.wait_for_selector("[data-testid=topology]")
    items = page.locator("[data-testid=topology]")
    want = st.topologies(5)
    assert items.count() == len(want)
    for k, t in enumerate(want):
        assert f"{t.components} component" in items.nth(k).inner_text() and f"genus {t.genus}" in items.nth(k).inner_text()
    n = page.evaluate("() => window.__toposlice.updates.length")
    items.nth(1).locator("button").click()
    wait_updates(page, n + 1, timeout_ms=120000)
    state = api(page, "/api/state")
    assert [c["components"] for c in state["chosen"]] == [[[list(a), list(b)] for a, b in c.components]
                                                          for c in want[1].choices]
    assert (state["components"], state["genus"]) == (want[1].components, want[1].genus)
