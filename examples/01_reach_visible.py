"""A seated agent sees a glass and reaches for it (visual model + correction)."""
import numpy as np

import eyehand

world = eyehand.World(seed=0)
world.add_object("table", "box", extents=(1.0, 0.7, 0.04), position=(0.0, 0.62, 0.70))
world.add_object("glass", "cylinder", radius=0.035, height=0.12, position=(0.20, 0.58, 0.78))
alice = world.add_agent("alice", posture_name="seated")
alice.set_gaze_now(0.0, np.radians(-30))

world.run(0.5)
req = alice.reach("glass")
world.run_until(lambda w: req.done, timeout=5.0)
for t, phase in req.timeline:
    print(f"{t:6.3f} s  {phase.value}")
print(f"status {req.status.value}, hand-to-grasp {100 * req.final_error:.2f} cm")
