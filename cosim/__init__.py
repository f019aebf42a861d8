"""The co-simulation side of tras-cosim: FMU build, master algorithm, scenarios, reports and CLI."""
