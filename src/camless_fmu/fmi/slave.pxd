# Compiled declarations of slave.py (see camless_fmu/_compiled.py): none. The module is compiled
# as it is (its step path is SpecSlaveCore, declared in slave_core.pxd); this file marks it as a
# module of the compiled step path.
