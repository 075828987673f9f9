"""Draw the workspace figures of docs/workspace.md (hybrid_workspace, one set per run).

    source env.sh && python docs/make_workspace_figures.py [--resolution 0.003] [--out DIR]

For each constraint set of the wrist centre S it runs ``hybrid_workspace --method both`` into
a temporary directory and copies the figures to ``docs/figures/workspace_<set>_<kind>.png``
(kind: 3d, slices, parameters), and prints each workspace.json's volumes and agreement. It
uses the cache of hybrid_workspace, so a second run only redraws.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path
from typing import List, Optional, Sequence

from hybrid_kinematics.workspace_cli import main as hybrid_workspace

SETS = {"strokes": "strokes", "strokes+passive": "passive", "strokes+passive+box": "box"}


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", default="0.003", help="m (default 0.003)")
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).resolve().parent / "figures", help="directory"
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows: List[str] = []
    for constraints, short in SETS.items():
        with tempfile.TemporaryDirectory() as tmp:
            code = hybrid_workspace(
                [
                    "--point",
                    "S",
                    "--constraints",
                    constraints,
                    "--method",
                    "both",
                    "--resolution",
                    args.resolution,
                    "--output",
                    tmp,
                    "--progress",
                    "off",
                ]
            )
            if code != 0:
                return code
            for kind in ("3d", "slices", "parameters"):
                shutil.copy(
                    Path(tmp) / f"workspace_{kind}.png",
                    args.out / f"workspace_{short}_{kind}.png",
                )
            data = json.loads((Path(tmp) / "workspace.json").read_text())
            a = data["agreement"]
            grid = data["methods"]["grid"]["volume_l"]
            rows.append(
                f"{constraints}: {data['volume_l']:.4f} l, grid {grid:.4f} l, "
                f"{a['volume_difference_percent']:+.3f} %, "
                f"Hausdorff {1e3 * a['hausdorff_m']:.2f} mm"
            )
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
