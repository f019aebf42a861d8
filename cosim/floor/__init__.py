"""The benchmark's floor: this project's FMUs with cores that compute nothing (:mod:`cosim.floor.build`)."""
