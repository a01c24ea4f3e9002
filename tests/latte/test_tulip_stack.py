"""The tulip: stacked blobs, each pushed into the last and nested in it, with brown seams."""

from __future__ import annotations

from lattebot.latte import pattern_measures as pm
from lattebot.latte.foam import SurfaceParams, SurfaceSim
from lattebot.latte.patterns import tulip

#: 192: at 128 x 128 the 3.5 cm/s film's thin seams merge two blobs (2 layers; 4 at 192 and 256)
N = 192


def test_tulip_is_nested_blobs_with_seams_and_mirror_symmetric() -> None:
    res = SurfaceSim(n=N, threads=1).run(tulip())
    cover, px = res.foam_fraction(), res.pixel_size
    st = pm.layers(cover, px)
    assert st.count >= 3 and st.nested >= 2  # measured 4 blobs, 3 nested pairs (the same at 256)
    assert all(a > b for a, b in zip(st.spans, st.spans[1:]))  # each smaller than the one it sits in
    assert pm.symmetry_iou(cover, px) >= 0.85  # measured 1.00
    # the seams are the coffee film between the foams of successive blobs: without it, one blob
    merged = SurfaceSim(n=N, threads=1, params=SurfaceParams(seam_pressure=0.0)).run(tulip())
    assert pm.layers(merged.foam_fraction(), px).count == 1
