"""The model cores compiled from their own Python source with mypyc, and loaded back for tests and benchmarks.

:mod:`cosim.compile.mypyc_build` compiles the cores of an FMU's staged packages (the build calls it);
:mod:`cosim.compile.cores` imports the cores of a built FMU into this process, privately, as the FMU does.
"""
