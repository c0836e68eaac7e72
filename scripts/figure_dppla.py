"""Draw docs/figures/dppla-example.png: a real wrist trajectory and its DPPLA targets.

The right wrist (RWRA/RWRB midpoint) of the kineticstoolkit tennis serve (Apache-2.0, also in
examples/captures/), the first 300 frames (6 s at 50 Hz), at rate 0.85 with the paper's band.

    .venv/bin/python scripts/figure_dppla.py
"""

from __future__ import annotations

from harness import ROOT
from mdb.capture import extract_tracks, read_capture
from mdb.dppla import approximate
from mdb.dppla.figure import plot_approximation


def main() -> None:
    capture = read_capture(ROOT / "examples" / "captures" / "tennis_serve.c3d")
    (track,) = extract_tracks(capture)
    X = track.samples[:300]
    a = approximate(X, rate=0.85)
    out = ROOT / "docs" / "figures" / "dppla-example.png"
    title = (
        f"tennis serve, right wrist: n = {len(X)}, K = {a.n_targets} (rate 0.85), "
        f"band {a.band}, RMS {a.rms * 1000:.1f} mm"
    )
    plot_approximation(out, X, a.indices, title=title)
    print(f"wrote {out.relative_to(ROOT)}: {title}")


if __name__ == "__main__":
    main()
