# What CI's PhotoBench-Sim smoke check (make bench-smoke; photoagent/bench/smoke.py)
# holds a smoke run to: the first `missions` missions of seed `seed`, judged by judge v2.
# - oracle_reach: how many of them oracle-reach meets. Another count means the
#   benchmark, the judge or the robot's reach changed: update it, and say why.
# - solve_reflect_floor: the last measured smoke success of solve+reflect (feasible
#   missions, moods included) minus one mission. Raise it when the agent improves.
seed: 0
missions: 12
oracle_reach: 12
solve_reflect_floor: 4
measured: {runs: b1ce773, judged: b1ce773, solve+reflect: 5, solve: 5, baseline: 0}
