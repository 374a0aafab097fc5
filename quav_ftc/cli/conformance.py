"""``quav-ftc conformance --out DIR [--fmus DIR]``: conformance evidence of the three FMUs, FMI cross-check layout.

Writes ``DIR/<Model>/`` per FMU: the FMU, its recorded inputs and reference outputs from the core, the
options file with tolerances measured for other hosts, a ReadMe and an OMSimulator replay script.
What each file holds and how it is made: :mod:`quav_ftc.system.conformance`.
"""

from __future__ import annotations

from pathlib import Path

from pyfmu_build.builder import BuildError
from quav_ftc.errors import UserError
from quav_ftc.system.conformance import write_evidence


def add_parser(subparsers, help_text: str) -> None:
    parser = subparsers.add_parser(
        "conformance", help=help_text,
        description="Write, per FMU, <Model>/<Model>.fmu with <Model>_in.csv, <Model>_ref.csv, <Model>_ref.opt, "
                    "<Model>_replay.lua and ReadMe.md, as the FMI cross-check repository lays out an exporting "
                    "tool's FMUs (for it, --out fmus/2.0/cs/linux64/quav-ftc/<version>).")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder of the model folders")
    parser.add_argument("--fmus", type=Path, default=None, metavar="DIR",
                        help="copy <Model>.fmu of each FMU from DIR (e.g. build/fmus) instead of building them "
                             "standalone into the model folders")
    parser.set_defaults(run=run)


def run(args) -> int:
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: exists and is not a folder")
    if args.fmus is not None and not Path(args.fmus).is_dir():
        raise UserError(f"--fmus {args.fmus}: not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        written = write_evidence(out, args.fmus)
    except BuildError as exc:
        raise UserError(f"building the FMUs into {out}: {exc}") from None
    except (OSError, ValueError) as exc:
        # the messages name the file (an FMU not found, not this quav-ftc's, a trace parameter it lacks)
        raise UserError(str(exc)) from None
    for model, evidence in written.items():
        s = evidence.sensitivity
        print(f"wrote {evidence.folder}/: {model}.fmu, {model}_ref.csv, {model}_ref.opt (RelTol {s.rtol:g}, "
              f"AbsTol {s.atol:g}: margin {s.margin:.0f} over the host deviations, largest "
              f"{s.worst_deviation:.2g}), ReadMe.md")
    return 0
