"""The quadrotor system archive: the three FMUs and the SSP archive of the closed loop.

:func:`build_ssp` (behind ``quav-ftc build``) writes into its folder:

- ``fmus/QuadrotorPlant.fmu``, ``fmus/FaultTolerantController.fmu``, ``fmus/Scenario.fmu``
  (:func:`quav_ftc.fmus.build.build_fmus`);
- ``quav_ftc.ssp``: ``SystemStructure.ssd``, ``resources/<FMU>.fmu`` and every parameter set
  ``resources/<set>.<Component>.ssv``. The SSD binds the default sets ``table1``, ``cc2``,
  ``constant`` (what any SSP engine runs); ``quav-ftc simulate --parameter-set NAME`` applies the
  others on top. One archive holds every set: the FMUs, the bulk of the archive, are not
  repeated per combination;
- in the archive's root, one SSP variant ``<set>.ssd`` per shipped set but ``default``: the same
  system and FMUs, each component bound to ``default`` merged with the set (inline), so that an
  engine applying only an SSD's own bindings runs that set (OMSimulator activates a variant by
  name: :func:`quav_ftc.system.engines.run_omsimulator` ``variant=``). Only the shipped sets
  have one: a ``--parameter-set FILE.ssv`` runs in our master only.

The SSD and .ssv files are the installed copy of the repository's ``ssp/``
(:func:`quav_ftc.system.quadrotor.system_files`).

``fmi_version=3`` (``quav-ftc build --fmi-version 3``) packs FMI 3.0 co-simulation FMUs of the same
slaves into the same system: the SSD, the parameter sets and the variants are the same files (SSP 1.0's
``ssc:Real`` connectors are the FMUs' Float64 variables, the Enumerations are bound as ``ssv:Integer``),
and the Controller carries its sampling as a periodic input clock, which our master ticks
(:mod:`quav_ftc.cosim.clocks`); its SSD annotation as a sampled component stays for FMI 2.0 hosts
reading the same SSD. ``clocks="step"`` (``quav-ftc build --fmi-version 3 --clocks step``) builds that
Controller without the clock, every ``fmi3DoStep`` a sample as in FMI 2.0 (the annotation tells our master
it is sampled): the all-FMI-3.0 archive that engines without event mode run (ecos, docs/cosim.md).

``--parameter-set FILE.ssv ...`` packs a user's own parameter sets too, each file named
``<set>.<Component>.ssv`` (Component: ``Scenario``, ``Controller`` or ``Plant``) and stored as
``resources/<set>.<Component>.ssv``, so that ``quav-ftc simulate ARCHIVE --parameter-set <set>``
applies it. Every file is checked before the archive is kept (:func:`check_parameter_files`): the
file name, the SSP 1.0 schema, every parameter against the component FMU's variables (name,
causality, type), and then the whole set by initialising the system with it, so a value the FMU
refuses (``controller = cc3``) is reported with the file and the FMU's reason.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from fmpy import read_model_description

from quav_ftc.cosim.components import settable_variable
from quav_ftc.cosim.master import CoSimulation
from quav_ftc.cosim.ssp_files import pack_ssp
from quav_ftc.cosim.system import read_parameter_file
from quav_ftc.fmus.build import build_fmus
from quav_ftc.system.quadrotor import COMPONENT_FMUS, parameter_set_names, system_files

SSP_NAME = "quav_ftc.ssp"


def build_ssp(out, fmus: dict | None = None, parameter_files=(), *, standalone: bool = False,
              fmi_version: int = 2, clocks: str | None = None) -> Path:
    """Pack ``<out>/quav_ftc.ssp`` from the FMUs ``{FMU name: path}`` (built into ``<out>/fmus`` if None).

    Parameters
    ----------
    out : path-like
    fmus : dict, optional
    parameter_files : sequence of path-like
        A user's own ``<set>.<Component>.ssv`` files to pack as well (module docstring).
    standalone : bool
        Build standalone FMUs (:mod:`quav_ftc.fmus.build`) when ``fmus`` is None.
    fmi_version : {2, 3}
        The FMI version of the FMUs built when ``fmus`` is None (module docstring).
    clocks : {None, "clock", "step"}
        How the Controller's clock is expressed when ``fmus`` is None (:func:`quav_ftc.fmus.build.build_fmus`).

    Returns
    -------
    pathlib.Path
        The archive.

    Raises
    ------
    ValueError
        A parameter file that does not pass :func:`check_parameter_files` (no archive is left).
    """
    out = Path(out)
    if fmus is None:
        fmus = build_fmus(out / "fmus", standalone=standalone, fmi_version=fmi_version, clocks=clocks)
    user_sets = check_parameter_files(parameter_files, fmus)
    described = system_files()
    resources = {f"resources/{name}.fmu": fmus[name] for name in COMPONENT_FMUS.values()}
    resources.update({f"resources/{name[len('parameters/'):]}": data for name, data in described.items()
                      if name.startswith("parameters/")})
    resources.update({name[len("variants/"):]: data for name, data in described.items()
                      if name.startswith("variants/")})
    resources.update({f"resources/{path.name}": path.read_bytes() for path in parameter_files})
    archive = pack_ssp(out / SSP_NAME, described["SystemStructure.ssd"].decode(), resources)
    try:
        for set_name, files in user_sets.items():
            _check_set_initialises(archive, set_name, files)
    except ValueError:
        archive.unlink()
        raise
    return archive


def check_parameter_files(paths, fmus: dict) -> dict:
    """Check a user's ``<set>.<Component>.ssv`` files against the FMUs; returns ``{set: [file, ...]}``.

    Raises
    ------
    ValueError
        A file name that is not ``<set>.<Component>.ssv``, a set name of the project's own, a
        component given twice in one set, a schema violation, or a parameter the component's FMU
        does not have as a settable variable of that type; each names the file and the element.
    """
    own = parameter_set_names()
    sets: dict = {}
    variables = {}
    for path in map(Path, paths):
        stem = path.name[:-len(".ssv")] if path.name.endswith(".ssv") else ""
        set_name, _, component = stem.rpartition(".")
        if not set_name or component not in COMPONENT_FMUS:
            raise ValueError(f"{path}: a parameter set file is named <set>.<Component>.ssv with Component one of "
                             f"{', '.join(COMPONENT_FMUS)} (e.g. my_fault.Scenario.ssv)")
        if set_name in own:
            raise ValueError(f"{path}: the project already has a parameter set {set_name!r} "
                             f"({', '.join(sorted(own))}); name yours differently")
        if any(other.name == path.name for other in sets.get(set_name, [])):
            raise ValueError(f"{path}: set {set_name!r} is given twice for {component}")
        binding = read_parameter_file(path)
        if component not in variables:
            model = read_model_description(str(fmus[COMPONENT_FMUS[component]]), validate=False)
            variables[component] = {v.name: v for v in model.modelVariables}
        for parameter in binding.parameters:
            settable_variable(variables[component], component, parameter, f"{path}: parameter {parameter.name!r}")
        sets.setdefault(set_name, []).append(path)
    return sets


def _check_set_initialises(archive: Path, set_name: str, files: list) -> None:
    """Initialise the system with the set on top of the SSD's bindings: the FMUs check every value."""
    try:
        with CoSimulation(archive, [set_name]) as cosim:
            cosim.initialise()
    except ValueError as exc:
        named = ", ".join(str(f) for f in files)
        raise ValueError(f"parameter set {set_name!r} ({named}): {exc}") from None


def default_ssp(fmi_version: int = 2) -> Path:
    """A freshly built archive (FMI ``fmi_version`` FMUs, linked) in a temporary folder (for tests and benchmarks)."""
    return build_ssp(Path(tempfile.mkdtemp(prefix="quav-build-")), fmi_version=fmi_version)
