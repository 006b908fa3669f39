"""A run loads only what it uses: scipy's ODE, spline, root-finding and special
function packages (about 0.7 s of start-up together) stay unloaded in a plain
hydro run and a self-gravitating one, and load where a scene needs them."""
import json
import subprocess
import sys

import pytest

HEAVY = ("scipy.integrate", "scipy.interpolate", "scipy.optimize", "scipy.special")
CODE = """
import json, sys
from parsph.cli import main
try:
    main(["run", sys.argv[1], "--out", sys.argv[2], "--overwrite", "--quiet",
          "--set", "run.max_steps=1"] + sys.argv[3:])
except SystemExit as e:
    assert not e.code, e.code
print(json.dumps(sorted(m for m in sys.modules if m in %r)))
""" % (HEAVY,)


def loaded(scene, out, *sets):
    p = subprocess.run([sys.executable, "-c", CODE, scene, str(out), *sets],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.splitlines()[-1])


@pytest.mark.parametrize("scene,sets", [("sod", ()), ("evrard", ("--set", "initial.n=300"))])
def test_a_plain_run_loads_no_heavy_scipy_package(tmp_path, scene, sets):
    assert loaded(scene, tmp_path / "run", *sets) == []


def test_the_gaussian_kernel_loads_scipy_special(tmp_path):
    assert loaded("sod", tmp_path / "run", "--set", "hydro.kernel=gaussian") == ["scipy.special"]
