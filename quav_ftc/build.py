"""``quav-ftc build [--out DIR]``: the three FMUs and the SSP archive of the closed loop.

Writes into ``--out`` (default ``build``):

- ``fmus/QuadrotorPlant.fmu``, ``fmus/FaultTolerantController.fmu``, ``fmus/Scenario.fmu``
  (:func:`quav_ftc.fmus.build_fmus`);
- ``quav_ftc.ssp``: ``SystemStructure.ssd``, ``resources/<FMU>.fmu`` and every parameter set
  ``resources/<set>.<Component>.ssv``. The SSD binds the default sets ``table1``, ``cc2``,
  ``constant`` (what any SSP engine runs); ``quav-ftc simulate --parameter-set NAME`` applies the
  others on top (quav_ftc.cosim.quadrotor). One archive holds every set: the FMUs, the bulk of
  the archive, are not repeated per combination.

The SSD and .ssv texts come from :mod:`quav_ftc.cosim.quadrotor`, the generator of the
committed ``ssp/`` files (a test checks that they are equal).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from .cli import UserError

SSP_NAME = "quav_ftc.ssp"


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("build", help="build the three FMUs and the .ssp archive",
                                   description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("build"), help="output folder (default: build)")
    parser.set_defaults(run=run)


def build_ssp(out, fmus: dict | None = None) -> Path:
    """Pack ``<out>/quav_ftc.ssp`` from the FMUs ``{FMU name: path}`` (built into ``<out>/fmus`` if None).

    Returns
    -------
    pathlib.Path
        The archive.
    """
    from .cosim.quadrotor import COMPONENT_FMUS, parameter_set_files, system_ssd
    from .cosim.ssp_files import pack_ssp
    from .fmus import build_fmus

    out = Path(out)
    if fmus is None:
        fmus = build_fmus(out / "fmus")
    resources = {f"resources/{name}.fmu": fmus[name] for name in COMPONENT_FMUS.values()}
    resources.update({f"resources/{name}": text.encode() for name, text in parameter_set_files().items()})
    return pack_ssp(out / SSP_NAME, system_ssd(), resources)


def run(args) -> int:
    from pyfmu_build.builder import BuildError

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        path = build_ssp(out)
    except (BuildError, OSError, ValueError) as exc:
        raise UserError(f"building into {out}: {exc}") from None
    print(f"wrote {out}/fmus/*.fmu and {path}")
    return 0


def default_ssp() -> Path:
    """A freshly built archive in a temporary folder (for tests and benchmarks)."""
    return build_ssp(Path(tempfile.mkdtemp(prefix="quav-build-")))
