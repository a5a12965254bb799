#!/bin/sh
# Times load + reconstruct of the breast Lt Lung and Heart and the NSCLC Lung-Left with the code
# of commit REV (built aside, in /tmp) and with this checkout, one after the other, twice; best
# of 3 each, after one warm call.
#   sh benchmarks/against_commit.sh REV
set -e
REV=${1:?usage: sh benchmarks/against_commit.sh REV}
PY=${PY:-.venv/bin/python}
W=$(mktemp -d)
git worktree add -f "$W/src" "$REV" -q
(cd "$W/src" && CARGO_TARGET_DIR="$W/target" "$OLDPWD/.venv/bin/maturin" build --release -q -o "$W/wheel")
"$PY" -m pip install -q --no-deps --target "$W/site" "$W"/wheel/*.whl
cat > "$W/time.py" <<'PYEOF'
import time, toposlice
import os
d = "../shared/data/rtstruct/"
for fn, name in [("dicompyler-breast-rtss.dcm", "Lt Lung"), ("dicompyler-breast-rtss.dcm", "Heart"),
                 ("mirp-nsclc-lung1-001-rs.dcm", "Lung-Left")]:
    f = d + fn
    if not os.path.exists(f):
        continue
    toposlice.reconstruct(toposlice.load(f, structure=name))
    best = min((lambda t: (toposlice.reconstruct(toposlice.load(f, structure=name)), time.perf_counter() - t)[1])(time.perf_counter()) for _ in range(3))
    print(toposlice.__file__, name, round(best * 1000), "ms")
PYEOF
for k in 1 2; do PYTHONPATH="$W/site" "$PY" "$W/time.py"; "$PY" "$W/time.py"; done
git worktree remove --force "$W/src"
echo "command: sh benchmarks/against_commit.sh $REV"
