"""Regenerate tests/data/corke_puma560.json from Corke's Robotics Toolbox for Python.

Not run by the tests (the toolbox is not a dependency of torquelab):
    python -m venv /tmp/rtb && /tmp/rtb/bin/pip install roboticstoolbox-python==1.5.0
    /tmp/rtb/bin/python tests/data/make_corke_puma560.py
"""
import json
import pathlib

import numpy as np
import roboticstoolbox as rtb

p = rtb.models.DH.Puma560()
pn = p.nofriction(coulomb=True, viscous=True)
QD = np.array([0.5, -0.3, 0.8, -0.2, 0.4, 0.6])
out = {
    "source": f"roboticstoolbox-python {rtb.__version__}, models.DH.Puma560(): inertia(q), "
    "coriolis(q, qd) of nofriction(), gravload(q); gravity (0, 0, -9.81)",
    "qd": QD.tolist(),
    "poses": {},
}
for name in ["qz", "qr", "qs", "qn"]:
    q = getattr(p, name)
    assert np.allclose(p.coriolis(q, QD), pn.coriolis(q, QD))
    out["poses"][name] = {
        "q": q.tolist(),
        "M": p.inertia(q).tolist(),
        "C": pn.coriolis(q, QD).tolist(),
        "g": p.gravload(q).tolist(),
    }
path = pathlib.Path(__file__).with_name("corke_puma560.json")
path.write_text(json.dumps(out, indent=1))
