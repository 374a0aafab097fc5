"""The slaves of the three quadrotor FMUs, installed with quav-ftc as ``quav_ftc.fmu_src``.

Each module is one pyfmu_build slave file (``pyfmu-build`` takes it as it is); they are not
imported as a package. :func:`quav_ftc.fmus.build.build_fmus` builds them.
"""
