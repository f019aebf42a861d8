"""How the benchmarks print a speed figure beside its target."""


def against_target(figure: str, target: str) -> str:
    """A measured figure beside its target, with no verdict: speed figures depend on the machine and its load."""
    return f"{figure} (target {target}; measured here: the figure depends on the machine and its load)"
