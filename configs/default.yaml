# PhotoAgent default configuration. Every key can be overridden with `-o section.key=value`
# on any command, with `--config FILE` (a YAML file of the same shape), or in run.yaml.
# Units follow DESIGN.md §3: metres and radians in code, degrees only in keys ending in _deg.

run:
  # The embedded default: the simulated world and the offline planner.
  scene: teddy_lab
  instruction: "Give the teddy bear a close-up shot."
  seed: 0

capture: {}
reconstruct: {}
detect: {}
parse-intent: {}

solve:
  servo:
    max_shift_fraction: 0.05   # one update moves the anchor by at most 5% of the image width
    tolerance_px: 0.5
    max_updates: 20

reflect:
  K: 3                 # iterations of Algorithm 1
  epsilon: 0.2         # stop when the best score gains less than this
  delta_theta_deg: 8.0
  delta_phi_deg: 8.0
  delta_rho_fraction: 0.1

execute: {}
