"""Audit a saved map's teleoperation properties and its linearity.

    python examples/01_models/02_audit_map.py maps/example PATH/TO/robottasks9
"""

from __future__ import annotations

import argparse

import numpy as np

from models import load_map
from models.data import load_demonstrations, prepare_tuples
from models.evaluation.linearity import linearity_curve
from models.evaluation.properties import audit_map


def main(map_dir: str, data: str) -> dict:
    m = load_map(map_dir, dtype=np.float64)  # float64 for finite-difference analysis
    splits = prepare_tuples(load_demonstrations(data, task=m.meta["data"]["task"]), k=m.k)
    states = splits.test[0]
    props = audit_map(m, states)
    curve = linearity_curve(m, states, np.array([0.25, 1.0, 2.0]))
    for key, value in props.items():
        print(f"{key:30s} {value}")
    for r, c in zip(curve["stick_norms"], curve["cosine_mean"]):
        print(f"cosine(f, linearisation) at stick norm {r:.2f}: {c:.4f}")
    return {"properties": props, "linearity": curve}


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("map_dir")
    p.add_argument("data")
    a = p.parse_args()
    main(a.map_dir, a.data)
