"""``tras-cosim info FMU``: what an FMU declares, for the user looking for a parameter's name."""
