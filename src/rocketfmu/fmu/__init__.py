"""The FMI side of rocketfmu, for the FMUs and their hosts:

- ``slaves``: the models behind the FMUs' entry scripts (``fmu_build/``): parameters in, steps,
  outputs out (standard library only: the FMUs carry it);
- ``description``: modelDescription post-processing (units, output dependencies, categories)
  and the slaves' shared setters and error reporting;
- ``master``: building the FMUs, the fmpy coupled master (``run_coupled``) and ``FmuInstance``;
- ``importers``: the same coupling in libcosim and ecos;
- ``loader.c`` and ``loader``: the FMUs' Linux binary (finds libpython, calls the Python slave
  through its C API in place of pythonfmu's C++ binary) and its build step.
"""
