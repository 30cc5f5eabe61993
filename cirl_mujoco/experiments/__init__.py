"""Everything that runs many seeded episodes and reports on them, in one home with one runner and one
results store: the benchmark protocol (evaluate, leaderboard), the paper's analyses and navigation
experiments, and the fidelity experiment. Each builds a list of seeded units; `runner.Runner` runs
them (in process, in local worker processes, or as Ray tasks) into a `results_store.ResultsStore`,
which makes every experiment resumable and its rows identical whichever way they were run.
"""
