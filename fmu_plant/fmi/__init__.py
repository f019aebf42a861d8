"""What both FMUs' slaves share: the slave base over pythonfmu (:mod:`.slave_base`) and the variable tables
both register (:mod:`.variable_tables`). It may import :mod:`fmu_plant.model`, nothing else of the project.
"""
