"""Issue 10: random malformed stacks and topology files, and random option combinations, fed to
the CLI: exit 0 with a valid mesh, or exit 2 with one line and no file left; never a traceback."""

from __future__ import annotations

import json
import os

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from toposlice.cli import main
from toposlice.io.mesh_files import MESH_FORMATS  # noqa: F401

EXAMPLES = int(os.environ.get("TOPOSLICE_PROPERTY_EXAMPLES", "40"))

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64), st.integers(-10**30, 10**30),
                    st.sampled_from([0, 1, 2, 5, -1, 0.5]))
junk = st.recursive(st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=5)),
                    lambda c: st.one_of(st.lists(c, max_size=4), st.dictionaries(st.text(max_size=4), c, max_size=3)),
                    max_leaves=12)


def square(x, s):
    return [[x, 0], [x + s, 0], [x + s, s], [x, s]]


@st.composite
def stacks(draw):
    slices = []
    for k in range(draw(st.integers(0, 4))):
        cs = [square(draw(st.sampled_from([0, 3, 6, 1])), draw(st.sampled_from([1, 2, 4, 0])))
              for _ in range(draw(st.integers(0, 3)))]
        if draw(st.booleans()) and cs:
            cs[0] = draw(junk)  # a broken contour
        z = draw(st.one_of(st.just(float(k)), numbers)) if draw(st.integers(0, 5)) == 0 else float(k)
        slices.append({"z": z, "contours": cs})
    doc = {"format": "toposlice-contours", "version": draw(st.sampled_from([1, 1, 1, True, 2, "1"])),
           "slices": slices}
    if draw(st.integers(0, 6)) == 0:
        doc = draw(junk)
    return doc


@st.composite
def topologies(draw):
    entries = [{"index": i, "components": draw(st.one_of(
        st.just([[[0], [0]]]), st.lists(st.lists(st.lists(st.one_of(st.integers(-2, 3), st.floats(0, 2),
                                                                      st.text(max_size=2)), max_size=3),
                                                          min_size=2, max_size=2), max_size=3), junk))}
               for i in range(draw(st.integers(0, 3)))]
    return {"format": "toposlice-topology", "version": draw(st.sampled_from([1, True])), "interspaces": entries}


OPTIONS = st.lists(st.sampled_from([
    ["--end-caps", "flat"], ["--end-caps", "none"], ["--joins", "bridge"], ["--smoothing", "none"],
    ["--smoothing", "loop"], ["--components", "1"], ["--genus", "0"], ["--genus", "-1"], ["--thickness", "2"],
    ["--thickness", "0"], ["--gaps", "error"], ["--gaps", "bridge"], ["--repair"], ["--min-area", "2"],
    ["--search-time", "0.1"], ["--every", "2"], ["--label", "1"], ["--structure", "x"], ["--voxel", "nan"],
    ["--objective", "paper"], ["--topology", "{topo}"],
]), max_size=4)


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                         HealthCheck.too_slow])
@given(doc=stacks(), topo=topologies(), options=OPTIONS, command=st.sampled_from(["reconstruct", "info", "enumerate",
                                                                                   "convert"]))
def test_cli_ends_in_a_valid_result_or_exit_2(tmp_path_factory, capsys, doc, topo, options, command):
    d = tmp_path_factory.mktemp("cli")
    src = d / "in.json"
    src.write_text(json.dumps(doc))
    (d / "topo.json").write_text(json.dumps(topo))
    out = d / ("out.json" if command == "convert" else "out.stl")
    argv = [command, str(src)]
    if command in ("reconstruct", "convert"):
        argv += ["-o", str(out)]
    allowed = {"reconstruct": None, "info": {"--every", "--label", "--structure", "--repair", "--min-area",
                                             "--search-time"},
               "enumerate": {"--every", "--label", "--structure", "--repair", "--min-area", "--search-time",
                             "--components", "--genus", "--objective"},
               "convert": {"--every", "--label", "--structure", "--repair", "--min-area"}}[command]
    for o in options:
        if allowed is None or o[0] in allowed:
            argv += [a.format(topo=d / "topo.json") for a in o]
    try:
        code = main(argv)
    except SystemExit as e:  # argparse
        code = e.code
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err and "internal error" not in cap.err, (argv, cap.err)
    assert code in (0, 2), (argv, code, cap.err)
    leftovers = [q for q in os.listdir(d) if q.startswith(".toposlice-")]
    assert not leftovers
    errors = [ln for ln in cap.err.splitlines() if not ln.startswith("toposlice: warning:")]
    if code == 2:
        assert len(errors) == 1, (argv, cap.err)
        assert not out.exists()
    elif command == "reconstruct":
        assert out.exists()
        if "--end-caps" not in argv or "none" not in argv:
            from toposlice.mesh.check import check_mesh, weld

            raw = out.read_bytes()
            rec = np.frombuffer(raw[84:], dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
            tri = rec["v"].reshape(-1, 3).astype(np.float64)
            v, f, _ = weld(tri, np.arange(len(tri)).reshape(-1, 3))
            assert check_mesh(v, f, crossings=0).ok
