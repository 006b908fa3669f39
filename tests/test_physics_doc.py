"""The numbers docs/physics.md quotes are those of the code."""
import math
import re

import numpy as np
from scipy.integrate import quad

from conftest import ROOT
from parsph.kernels import GAUSSIAN, w_shape
from parsph.physics.smoothing import _iterate

TEXT = (ROOT / "docs" / "physics.md").read_text()


def test_untruncated_gaussian_mass_loss():
    """The unrenormalised Gaussian exp(-q^2) / pi^(d/2) cut at q = 3 holds
    1 - 4.40e-4 of the mass in 3D and 1 - 1.23e-4 in 2D (the doc said 1.2e-4
    for 3D), by quadrature of the kernel as implemented."""
    lost = {}
    for d, area in ((2, 2 * math.pi), (3, 4 * math.pi)):
        inside = quad(lambda q: area * q ** (d - 1) * w_shape(q, GAUSSIAN), 0.0, 3.0,
                      epsabs=1e-15, epsrel=1e-13)[0] / math.pi ** (d / 2)
        lost[d] = 1.0 - inside
    print(lost)
    m = re.search(r"lose (\S+) of the mass in 3D, (\S+) in 2D", TEXT)
    assert m, "the doc no longer quotes the Gaussian's lost mass in 3D and 2D"
    assert float(m.group(1)) == float(f"{lost[3]:.1e}")
    assert float(m.group(2).rstrip(")")) == float(f"{lost[2]:.1e}")


def test_iterative_h_growth_of_an_empty_kernel():
    """N_i = 0 grows h by (1 + 2) / 2 = 1.5 (the doc said 2); the ratio's cap of 3
    makes a kernel with few neighbours at most double."""
    grown = _iterate(np.ones(3), np.array([0, 1, 50]), 50, 3)
    print(grown)
    assert grown[0] == 1.5 and grown[1] == 2.0 and grown[2] == 1.0
    assert "a factor 1.5 growth" in TEXT and "h at most doubles" in TEXT
