"""The FMI side: the loader that goes into each FMU's binary slot (``loader.c``, built by
``rocketfmu fmu build``) and its build step (:mod:`rocketfmu.fmu.loader`)."""
