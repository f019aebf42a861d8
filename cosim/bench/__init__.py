"""The benchmarks: the closed loop against a floor of trivial FMUs and in other tools (:mod:`.closed_loop`), and
campaign throughput (:mod:`.sweep`). Each reports ratios measured side by side in one run."""
