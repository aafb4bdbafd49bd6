# SPDX-License-Identifier: Apache-2.0
"""Regenerate the committed figures of the paper's six examples (docs/figures/).

    python -m lbcs_ros.viz.figures            # or: docs/make_figures.sh

Each scenario in config/scenarios/ is integrated in safe mode and drawn with the default
panels: Examples 6.1 and 7.2 as Figs. 3 and 4, 8.2 as Fig. 6, 9.2 and 9.3 as Figs. 9
and 10, 9.4 as Fig. 11. The PNGs are reduced to a 256-colour palette (line art loses
nothing visible) to stay well under 300 KB each.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from PIL import Image

from lbcs_ros.core import ScenarioError
from lbcs_ros.scenario import load_scenario
from lbcs_ros.viz.errors import PlotError
from lbcs_ros.viz.plot import plot_run

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = ("example_6_1", "example_7_2", "example_8_2", "example_9_2", "example_9_3",
            "example_9_4")
# Detection snapshots (seconds), read off the switching records so that each shows a
# different action landmark; None is the default (evenly spaced along the path).
SNAPSHOTS: dict[str, tuple[float, ...] | None] = {
    "example_8_2": None,  # 0.07 s: landmark 1, 2.48 s: 7, 3.59 s: 13, 4.08 s: 12
    # 4 s: p 19; 22 s: p 13; 35 s: p 30; 44 s: p 7 (p = landmark id + 1).
    "example_9_4": (4.0, 22.0, 35.0, 44.0),
}


def shrink_png(path: Path) -> None:
    """Rewrite a PNG with a 256-colour palette, no dithering (flat colours stay flat)."""
    with Image.open(path) as im:
        rgb = im.convert("RGB")
    rgb.quantize(colors=256, method=Image.Quantize.MEDIANCUT,
                 dither=Image.Dither.NONE).save(path, optimize=True)


# Close-ups of the spatial panels where the switching is too dense to read in the whole
# world: (zoom box xmin, xmax, ymin, ymax in m, snapshot times in s).
ZOOMS: dict[str, tuple[tuple[float, float, float, float], tuple[float, ...]]] = {
    # The run of quick switches before the target takes over: 39.6 s: p 23; 41.5 s: p 25;
    # 44 s: p 7; 46.3 s: p 4 (the lighthouse remark under (39): none of them is reached).
    "example_9_4": ((15.0, 28.0, 13.0, 28.0), (39.6, 41.5, 44.0, 46.3)),
}


def make(out_dir: Path, scenarios: Path, names: Sequence[str] = EXAMPLES) -> list[Path]:
    """Simulate and draw each example (and its close-up); return the figures written."""
    written = []
    for name in names:
        run = load_scenario(scenarios / f"{name}.yaml").run(mode="safe")
        written.append(plot_run(run, out_dir / f"{name}.png", at=SNAPSHOTS.get(name)))
        if name in ZOOMS:
            box, at = ZOOMS[name]
            written.append(plot_run(run, out_dir / f"{name}_zoom.png",
                                    panels=["trajectory", "detection"], at=at, zoom=box,
                                    title=f"{name}: close-up of the switching, x in "
                                    f"[{box[0]:g}, {box[1]:g}] m, y in [{box[2]:g}, {box[3]:g}] m"))
    for path in written:
        shrink_png(path)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lbcs_ros.viz.figures",
                                     description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "figures",
                        help="folder for the PNGs (default: docs/figures)")
    parser.add_argument("--scenarios", type=Path, default=REPO / "config" / "scenarios",
                        help="folder of the example scenario files")
    parser.add_argument("names", nargs="*", default=list(EXAMPLES),
                        help="examples to draw (default: all six)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        for path in make(args.out, args.scenarios, args.names):
            print(f"wrote {path} ({path.stat().st_size // 1024} KB)")
    except (ScenarioError, PlotError) as exc:
        print(f"figures: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
