"""Identification of the plant from an open-loop experiment, through the plant FMU.

- :mod:`.excitation`: the PWM profile to play on a rig, and the ranges it keeps to;
- :mod:`.experiment`: the experiment CSV format, its reader (every bad-data case one line) and writer;
- :mod:`.plant_run`: the plant FMU driven by a recorded PWM at the recording's sample period;
- :mod:`.fit`: the output-error least-squares fit;
- :mod:`.statistics`: its estimates, covariance, intervals and correlations;
- :mod:`.pool`: the plant simulations of a finite-difference Jacobian on worker processes;
- :mod:`.synthetic`: the plant FMU's own response to the excitation, as an experiment;
- :mod:`.report`: ``identified.toml``, ``report.md`` and the figures (:mod:`.files`: each whole or absent);
- :mod:`.defaults`: the commands' defaults and marks, light enough for the CLI's parser;
- :mod:`.commands`: what ``tras-cosim experiment ident`` and ``tras-cosim identify`` do (``cosim.cli`` parses them).

It uses the master's pieces (``run/``), the scenarios (``system/``) and the campaigns' worker initialiser
(``sweep/``); its benchmark is ``cosim/bench/identify.py``.
"""
