# photoagent bench: the paper's evaluation (Sec. IV) on the simulated scenes.
# Tasks (Table I, spatial reasoning): each scene's own instruction, judged by the ground
# truth with the checks below: [kind, object label(, region)], kinds as in
# photoagent/sim/evaluate.py::check (full: whole in frame; visible: less than half hidden).
tasks:
  easy:    # centre a single banana
    scene: banana
    checks: [[center, banana], [full, banana]]
  medium:  # a top-down look into the cleaning robot's cabin: is it full?
    scene: cabin
    checks: [[top-down, cabin], [full, cabin], [visible, debris]]
  hard:    # the cup centred, the can in the upper-right quadrant, nothing moved
    scene: cup_can
    checks: [[center, cup], [region, can, upper-right quadrant], [full, cup], [full, can]]
# The eight scenarios of tab:scenarios (the aesthetic study), each with its own
# instruction; judged by ground-truth composition metrics, baseline view vs final photo.
scenarios: [girl_portrait, girl_reading, man_whiteboard, girl_library, teddy_lab,
            dolls_confrontation, robodog_factory, truck_warehouse]
seeds: 20          # scene variants per task (jittered positions, yaws, colours)
scenario_seed: 0
