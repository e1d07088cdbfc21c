"""Train an action map, save it, load it and drive it with a stick.

    python examples/01_models/01_train_and_deploy.py PATH/TO/robottasks9 --task pouring
"""

from __future__ import annotations

import argparse

import numpy as np

from models import load_map
from models.data import load_demonstrations, prepare_tuples
from models.deploy import save_map
from models.training import TrainConfig, train_ensemble


def main(data: str, task: str | None = "pouring", variant: str = "noah", epochs: int = 50,
         out: str = "maps/example") -> dict:
    splits = prepare_tuples(load_demonstrations(data, task=task), k=3)
    # three seeds train as one batched model; keep the best on validation
    members = train_ensemble(variant, [splits] * 3, [0, 1, 2], TrainConfig(epochs=epochs))
    best = min(members, key=lambda m: m.validation_mse)
    folder = save_map(best, out)

    m = load_map(folder)
    x = splits.test[0][:1]                          # (1, 7): a held-out state
    stick = np.array([[1.0, 0.0]])                  # full deflection to the right
    xdot = m(x, m.latent_from_stick(stick))         # (1, 7): state change over k samples
    back = m(x, m.latent_from_stick(-stick))
    print(f"{m.variant}: seed {best.seed}, validation MSE {best.validation_mse:.4f}")
    print("f(x, right) =", np.round(xdot[0], 4))
    print("f(x, left)  =", np.round(back[0], 4), "(the negative, for an odd map)")
    return {"map": str(folder), "xdot": xdot, "reverse": back}


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("data")
    p.add_argument("--task", default="pouring")
    p.add_argument("--variant", default="noah")
    p.add_argument("--epochs", type=int, default=50)
    p.add_argument("--out", default="maps/example")
    a = p.parse_args()
    main(a.data, a.task, a.variant, a.epochs, a.out)
