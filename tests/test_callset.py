"""Call sets (apitrace CALLSET syntax over tracevm call numbers)."""
import os

import numpy as np
import pytest

from tracevm.tools.callset import CallSet, CallSetError, SnapshotWriter, call_kinds


def sel(cs, n=40, draws=(), frames=()):
    """Which of calls 0..n-1 the set selects, given which are draws / frame ends."""
    out = []
    for i in range(n):
        kinds = set()
        if i in draws:
            kinds.add("draw")
        if i in frames:
            kinds.add("frame")
        if cs.contains(i, kinds):
            out.append(i)
    return out


def test_single_list_and_ranges():
    assert sel(CallSet.parse("10")) == [10]
    assert sel(CallSet.parse("1,2,4")) == [1, 2, 4]
    assert sel(CallSet.parse("1 2  4")) == [1, 2, 4]
    assert sel(CallSet.parse("3-6")) == [3, 4, 5, 6]
    assert sel(CallSet.parse("0-10/3")) == [0, 3, 6, 9]
    assert sel(CallSet.parse("5-9/2, 20")) == [5, 7, 9, 20]
    assert sel(CallSet.parse("35-")) == [35, 36, 37, 38, 39]
    assert sel(CallSet.parse("*"), 5) == [0, 1, 2, 3, 4]
    assert 10 in CallSet.parse("10") and 11 not in CallSet.parse("10")


def test_draw_and_frame_filters():
    draws, frames = {3, 7, 12, 30}, {13, 31}
    assert sel(CallSet.parse("0-20/draw"), draws=draws, frames=frames) == [3, 7, 12]
    assert sel(CallSet.parse("draw"), draws=draws, frames=frames) == [3, 7, 12, 30]
    assert sel(CallSet.parse("*/draw"), draws=draws, frames=frames) == [3, 7, 12, 30]
    assert sel(CallSet.parse("frame"), draws=draws, frames=frames) == [13, 31]
    assert sel(CallSet.parse("20-40/frame"), draws=draws, frames=frames) == [31]
    assert sel(CallSet.parse("frame, 4"), draws=draws, frames=frames) == [4, 13, 31]


def test_kinds_by_name():
    assert call_kinds("DrawIndexedPrimitive") == {"draw"}
    assert call_kinds("pd3dDevice->DrawPrimitive") == {"draw"}
    assert call_kinds("glEnd") == {"draw"}
    assert call_kinds("SwapBuffers") == {"frame"}
    assert call_kinds("tvPresent") == {"frame"}
    assert call_kinds("glTexEnvf") == frozenset()
    # a glCallList that drew, as the observer saw it
    assert call_kinds("glCallList", is_draw=True) == {"draw"}
    cs = CallSet.parse("0-100/draw")
    assert cs.contains_call(5, "DrawPrimitive") and not cs.contains_call(5, "SetTexture")


def test_file(tmp_path):
    (tmp_path / "calls.txt").write_text("# interesting calls\n3\n7-9  # the emboss pass\n@more.txt\n")
    (tmp_path / "more.txt").write_text("frame\n")
    cs = CallSet.parse("@calls.txt", base_dir=str(tmp_path))
    assert sel(cs, 20, frames={15}) == [3, 7, 8, 9, 15]
    assert cs.last is None
    assert CallSet.parse("1,5-8").last == 8


@pytest.mark.parametrize("bad", ["x", "3-1", "1-5/0", "1-5/fbo", "--", "1-2-3", "@/nonexistent/file"])
def test_errors(bad):
    with pytest.raises(CallSetError) as ei:
        CallSet.parse(bad)
    assert str(ei.value)


def test_snapshot_writer(tmp_path):
    class Backend:
        def __init__(self):
            self.img = np.zeros((2, 3, 4), np.uint8)

        def read(self):
            return self.img

    class Device:
        backend = Backend()

    dev = Device()
    w = SnapshotWriter(CallSet.parse("0-10/draw"), str(tmp_path / "snaps"))
    for call_no, name in enumerate(["SetTexture", "DrawPrimitive", "SetRenderState", "glCallList"]):
        dev.backend.img = np.full((2, 3, 4), call_no * 10, np.uint8)
        if name in ("DrawPrimitive", "glCallList"):
            w.on_draw(call_no, None, dev)
        w.on_call(call_no, name, [], None, dev)
    assert [os.path.basename(p) for p in w.written] == ["call_000001.png", "call_000003.png"]
    from PIL import Image
    # opaque RGB, as the screen showed it; alpha=True keeps the framebuffer's alpha
    img = np.asarray(Image.open(w.written[1]))
    assert img.shape == (2, 3, 3) and (img == 30).all()
    wa = SnapshotWriter(CallSet.parse("0-10/draw"), str(tmp_path / "alpha"), alpha=True)
    dev.backend.img = np.full((2, 3, 4), 40, np.uint8)
    wa.on_draw(5, None, dev)
    wa.on_call(5, "DrawPrimitive", [], None, dev)
    img = np.asarray(Image.open(wa.written[0]))
    assert img.shape == (2, 3, 4) and (img == 40).all()
