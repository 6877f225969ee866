"""photoagent bench: the paper's evaluation (Sec. IV) on the simulated scenes, judged by
the ground truth. plan (the jobs of a suite), missions (PhotoBench-Sim's), runner (one
`photoagent run` a job, locally or on Ray), judge and oracle (the truth's side, apart
from the agent), tables (results.json, results.md, figures), lmm (the Direct-6-DoF
loops and the adherence judge, where an LMM is configured)."""
