"""The native FMUs: RocketFMU and Recovery compiled from C (no Python on the host).

The C sources live here (the models' callbacks, the FMI API per version) and in core/native (the
physics, shared with the library's compiled kernel); the Python modules generate the model
descriptions and resources and drive the cross-compiler.
"""
