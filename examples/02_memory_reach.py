"""The paper's bar scene: the glass leaves the view, the agent reaches by memory, looks back and
re-targets mid-reach. Prints the timeline and how far off the memory reach was."""
from eyehand.scenarios import build_world, duration, load

data = load("bar-remembered")
world = build_world(data, seed=1)
world.run(duration(data))
req = world.agent("alice").requests[-1]
print("phases:", " -> ".join(req.phases()))
print(f"hand to grasp point when re-targeting: {100 * req.retarget_distance:.1f} cm")
print(f"final error: {100 * req.final_error:.2f} cm ({req.status.value})")
