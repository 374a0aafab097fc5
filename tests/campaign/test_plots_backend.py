"""The plot modules select no matplotlib backend: importing or using them must not switch a
notebook's inline backend to Agg (which silently disables inline plots for the whole session)."""

import subprocess
import sys
import textwrap


def test_campaign_and_analysis_plots_keep_the_session_backend(tmp_path):
    script = textwrap.dedent(f"""
        import math
        from pathlib import Path
        from types import SimpleNamespace
        import matplotlib
        matplotlib.use("svg")   # stands for a notebook's inline backend
        import control
        import matplotlib.pyplot as plt
        from quav_ftc.analysis import plots as analysis_plots
        from quav_ftc.campaign import plots as campaign_plots

        out = Path({str(tmp_path)!r})
        loop = control.tf([4.0], [1.0, 2.0, 0.0])
        analysis_plots.plot_bode("X", [("loop", loop)], out / "bode.png")
        analysis_plots.plot_nyquist("X", [("loop", loop)], out / "nyquist.png")
        rows = [{{"controller": c, "status": "ok", "recovery_time_s_Z": t}}
                for c in ("adrc", "cc2") for t in (0.5, 1.0, math.inf)]
        spec = SimpleNamespace(success=SimpleNamespace(channels=("Z",)))
        assert campaign_plots.plot_recovery_boxplots(rows, spec, out / "box.png") is not None
        assert matplotlib.get_backend() == "svg", matplotlib.get_backend()
        assert plt.get_fignums() == [], plt.get_fignums()   # nothing left open in pyplot
        for name in ("bode.png", "nyquist.png", "box.png"):
            assert (out / name).read_bytes()[:8] == b"\\x89PNG\\r\\n\\x1a\\n", name
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
