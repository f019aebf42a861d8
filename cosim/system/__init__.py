"""The closed loop as data: the system description (:mod:`.description`, ``system.toml``), scenarios read
(:mod:`.scenario`, the built-in ones in ``scenarios/``) and written (:mod:`.scenario_writer`), and a scenario's
check against the FMUs' variables (:mod:`.scenario_check`). Imports only :mod:`cosim.common`."""
