"""camless-fmu: FMI 2.0 co-simulation components of a piezo-hydraulic camless valve actuator.

Physics cores (FMI-free): :mod:`.piezo`, :mod:`.servo`, :mod:`.hydraulic`, :mod:`.lift`,
:mod:`.controller`; parameters: :mod:`.params`; FMU interface: :mod:`.fmu_interface` and
:mod:`.fmu_specs`; co-simulation master: :mod:`.master`.
"""

__version__ = "0.1.0"
