"""Soechting & Flanders' two models on one target, and the reach solvers on a workspace."""
import numpy as np

from eyehand.body import build_humanoid
from eyehand.reach import solve_reach
from eyehand.sensorimotor import arm_angles

for model in ("memory", "visual"):
    theta, beta, eta, alpha = arm_angles([0.0, 0.5, 0.0], model, "right")
    print(f"{model:6s} theta {theta:5.1f}  beta {beta:5.1f}  eta {eta:5.1f}  alpha {alpha:6.1f} deg")

body = build_humanoid(1.75)
rng = np.random.default_rng(0)
targets = rng.uniform((-0.1, 0.25, -0.35), (0.35, 0.5, 0.1), size=(200, 3))
for corrector in (None, "ccd", "accurate", "dls"):
    model = "memory" if corrector is None else "visual"
    errs = [solve_reach(body, p, side="right", model=model, corrector=corrector).position_error for p in targets]
    print(f"{model:6s} + {str(corrector):8s} mean wrist error {100 * np.mean(errs):6.2f} cm")
