"""Write the conformance vector of the implicit discretisation (``docs/law.md`` §8.1).

The NumPy oracle (:class:`fxtc.reference.ReferenceController`) replays the recorded inputs of
``example_a_compensated.json`` with ``discretisation = "implicit"``; the expected values are
its results. Run from the repository root::

    python scripts/implicit_vector.py
"""

from __future__ import annotations

import json
from pathlib import Path

from fxtc.reference import ReferenceController

VECTORS = Path(__file__).resolve().parent.parent / "tests" / "data" / "vectors"


def main() -> None:
    """Write ``tests/data/vectors/example_a_compensated_implicit.json``."""
    src = json.loads((VECTORS / "example_a_compensated.json").read_text(encoding="utf-8"))
    cfg = dict(src["config"])
    cfg["discretisation"] = "implicit"
    ctrl = ReferenceController.from_config(cfg)
    steps = []
    for s in src["steps"]:
        u = ctrl.step(s["x"], s["xd"], s["xd_dot"], s["xd_ddot"], s["dt"])
        steps.append(
            {
                **{k: s[k] for k in ("t", "dt", "x", "xd", "xd_dot", "xd_ddot")},
                "u": u,
                "z": ctrl.z.tolist(),
                "varrho": ctrl.varrho.tolist(),
                "theta_hat": ctrl.theta_hat.tolist(),
                "s": ctrl.filter_state.tolist(),
            }
        )
    doc = {
        "name": "example_a_compensated_implicit",
        "description": (
            "Paper example (74), compensated mode, implicit discretisation (docs/law.md 8.1); "
            "the inputs are those of example_a_compensated (an abrupt fault at t = 0.2 s)."
        ),
        "tolerance": src["tolerance"],
        "config": ctrl.to_config(),
        "steps": steps,
    }
    out = VECTORS / "example_a_compensated_implicit.json"
    out.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
