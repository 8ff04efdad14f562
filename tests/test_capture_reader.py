"""The apitrace reader and importer on damaged and unusual input: truncated captures,
corrupt Snappy chunks, unknown format versions and random byte flips (a fuzz test over the
corpus) each end with a clear error naming the byte offset (and the call), never a
traceback; other containers (gzip) read the same; the command line's import, selection,
report and --strict."""
from __future__ import annotations

import gzip
import random
import struct
from pathlib import Path

import pytest

cramjam = pytest.importorskip("cramjam", reason="the capture extra reads Snappy captures")

import tracevm.api as tv  # noqa: E402
from tracevm.capture.container import CaptureError, payload_of, read_payload  # noqa: E402
from tracevm.capture.importer import import_file, import_payload  # noqa: E402
from tracevm.capture.reader import parse  # noqa: E402
from tracevm.cli import main  # noqa: E402
from tracevm.errors import TraceError  # noqa: E402

HERE = Path(__file__).resolve().parent / "captures"
CAPTURES = sorted(HERE.glob("*.trace"))
GEARS = HERE / "glxgears.trace"


def _snappy_file(payload: bytes, chunk: int = 1 << 20) -> bytes:
    out = [b"at"]
    for i in range(0, len(payload), chunk):
        block = bytes(cramjam.snappy.compress_raw(payload[i:i + chunk]))
        out.append(struct.pack("<I", len(block)) + block)
    return b"".join(out)


def _import_bytes(tmp_path, data: bytes, name="x.trace"):
    p = tmp_path / name
    p.write_bytes(data)
    return import_file(p)


def test_gzip_container_reads_like_snappy(tmp_path):
    payload = read_payload(GEARS)
    p = tmp_path / "gears.trace"
    p.write_bytes(gzip.compress(payload))
    assert import_file(p).text == import_file(GEARS).text


def test_chunking_is_invisible(tmp_path):
    """Chunk boundaries cut through events: small chunks give the same calls."""
    payload = read_payload(GEARS)
    p = tmp_path / "small-chunks.trace"
    p.write_bytes(_snappy_file(payload, chunk=777))
    assert read_payload(p) == payload


def test_truncated_capture(tmp_path):
    data = GEARS.read_bytes()
    with pytest.raises(TraceError) as e:
        _import_bytes(tmp_path, data[:len(data) // 2])
    msg = e.value.diagnostics[0].message
    assert "truncated chunk" in msg and "file offset" in msg


def test_truncated_stream_names_offset_and_call(tmp_path):
    payload = read_payload(GEARS)
    cut = payload[:len(payload) * 3 // 4]
    p = tmp_path / "cut.trace"
    p.write_bytes(gzip.compress(cut))
    try:
        res = import_file(p)
    except TraceError as e:
        msg = e.diagnostics[0].message
        assert "stream offset" in msg and "call " in msg, msg
    else:  # the cut fell between calls: the calls before it are kept, the last is incomplete
        assert res.calls > 0


def test_corrupt_chunk(tmp_path):
    data = bytearray(GEARS.read_bytes())
    data[6:40] = bytes(34)           # the first chunk's Snappy preamble and first literal
    with pytest.raises(TraceError) as e:
        _import_bytes(tmp_path, bytes(data))
    msg = e.value.diagnostics[0].message
    assert "offset" in msg, msg


def test_unknown_version(tmp_path):
    payload = bytearray(read_payload(GEARS))
    assert payload[0] == 6
    payload[0] = 7
    p = tmp_path / "v7.trace"
    p.write_bytes(_snappy_file(bytes(payload)))
    with pytest.raises(TraceError) as e:
        import_file(p)
    assert "unknown apitrace format version 7" in e.value.diagnostics[0].message


def test_not_a_capture(tmp_path):
    with pytest.raises(TraceError) as e:
        _import_bytes(tmp_path, b"hello, this is text\n")
    assert "not an apitrace capture" in e.value.diagnostics[0].message


def test_incomplete_last_call_is_kept(tmp_path):
    """A capture cut short by a signal ends inside a call: the calls before it stay."""
    payload = read_payload(GEARS)
    calls = list(parse(payload))
    last = calls[-1]
    cut = payload[:last.offset + 3]      # into the enter event of the last call
    p = tmp_path / "cut.trace"
    p.write_bytes(_snappy_file(cut))
    try:
        res = import_file(p)
        assert res.calls >= len(calls) - 1
    except TraceError as e:
        assert f"call {last.no}" in e.diagnostics[0].message


def _fuzz_cases(seed: int, n: int):
    rng = random.Random(seed)
    for cap in CAPTURES:
        payload = read_payload(cap)
        data = cap.read_bytes()
        for _ in range(n):
            kind = rng.choice(("flip-file", "flip-stream", "truncate-stream", "zero-run"))
            if kind == "flip-file":
                b = bytearray(data)
                i = rng.randrange(2, len(b))
                b[i] ^= 1 << rng.randrange(8)
                yield cap.name, kind, bytes(b)
            else:
                b = bytearray(payload)
                i = rng.randrange(len(b))
                if kind == "flip-stream":
                    b[i] ^= 1 << rng.randrange(8)
                elif kind == "truncate-stream":
                    del b[i:]
                else:
                    b[i:i + rng.randrange(1, 64)] = bytes(rng.randrange(1, 64))
                yield cap.name, kind, gzip.compress(bytes(b), compresslevel=1)


def test_fuzz_never_a_traceback(tmp_path):
    """Random damage to every capture of the corpus: the import either works or fails with
    a TraceError naming an offset -- no other exception, no hang."""
    p = tmp_path / "fuzz.trace"
    outcomes = {"ok": 0, "error": 0}
    for name, kind, data in _fuzz_cases(1234, 12):
        p.write_bytes(data)
        try:
            res = import_file(p)
            outcomes["ok"] += 1
            # what a damaged capture imports to is still a trace the checker can judge
            try:
                tv.check(tv.loads(res.text, "fuzz.tvtrace"))
            except TraceError:
                pass
        except TraceError as e:
            msg = e.diagnostics[0].message
            assert "offset" in msg or "not an apitrace capture" in msg or "version" in msg, \
                (name, kind, msg)
            outcomes["error"] += 1
    assert outcomes["error"] > 0 and sum(outcomes.values()) == 12 * len(CAPTURES)


def test_cli_import_writes_trace_and_arrays(tmp_path, capsys):
    out = tmp_path / "te.trace"
    assert main(["import", str(HERE / "draw-arrays-start.trace"), "-o", str(out), "--report"]) == 0
    text = out.read_text()
    assert 'tvLoadArray("te.npz"' in text and (tmp_path / "te.npz").exists()
    rep = capsys.readouterr().out
    assert "imported:" in rep and "glDrawArrays" in rep and "dropped: window system" in rep
    assert main(["check", str(out)]) == 0
    # the written trace renders like the in-memory import
    a = tv.run(tv.load(out)).frames
    b = tv.run(tv.load(HERE / "draw-arrays-start.trace")).frames
    assert len(a) == len(b) and all((x == y).all() for x, y in zip(a, b))


def test_cli_import_frames_selection(tmp_path):
    out = tmp_path / "g.trace"
    assert main(["import", str(GEARS), "-o", str(out), "--frames", "1-1"]) == 0
    res = tv.run(tv.load(out))
    full = tv.run(tv.load(GEARS))
    assert len(res.frames) == 1 and (res.frames[0] == full.frames[1]).all()
    assert main(["import", str(GEARS), "-o", str(out), "--frames", "x"]) == 2


def test_cli_import_calls_selection(tmp_path):
    out = tmp_path / "g.trace"
    assert main(["import", str(GEARS), "-o", str(out), "--calls", "0-20"]) == 0
    lines = [ln for ln in out.read_text().splitlines() if "// #" in ln]
    assert lines[-1].endswith("#20") or "#20 " in lines[-1]


def test_cli_run_capture_directly(tmp_path):
    png = tmp_path / "g.png"
    assert main(["run", str(GEARS), "-o", str(png)]) == 0 and png.exists()


def test_cli_bad_capture_is_error_not_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.trace"
    data = GEARS.read_bytes()
    bad.write_bytes(data[:len(data) // 3])
    assert main(["run", str(bad), "-o", str(tmp_path / "x.png")]) == 1
    err = capsys.readouterr().err
    assert "bad.trace" in err and "offset" in err and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()
    out = tmp_path / "o.trace"
    assert main(["import", str(bad), "-o", str(out)]) == 1
    assert not out.exists()


@pytest.mark.parametrize("how", ["zlib", "brotli"])
def test_repacked_containers(how):
    """``apitrace repack --zlib`` / ``--brotli`` of a corpus capture: the same import, and
    recognised as a capture by the command line (Brotli has no magic bytes)."""
    from tracevm.capture.container import is_capture
    p = HERE / "repacked" / f"draw-arrays-start.{how}.trace"
    assert is_capture(p)
    assert import_file(p, side_name="x.npz").text == \
        import_file(HERE / "draw-arrays-start.trace", side_name="x.npz").text


def test_text_trace_is_not_a_capture():
    from tracevm.capture.container import is_capture
    root = Path(__file__).resolve().parent.parent / "traces"
    assert not any(is_capture(p) for p in root.glob("*.trace"))


def test_unsupported_calls_warn_and_strict_fails(tmp_path, capsys):
    # (fog-modes was the example until fog was modelled; glBlendFuncSeparate is GL 1.4)
    fog = HERE / "blend-func.trace"
    out = tmp_path / "blend.trace"
    assert main(["import", str(fog), "-o", str(out), "--report"]) == 0
    captured = capsys.readouterr()
    assert "call 387: warning: glBlendFuncSeparate is not modelled by tracevm" in captured.err
    assert "unsupported (not modelled by tracevm)" in captured.out
    assert "// unsupported: glBlendFuncSeparate(" in out.read_text()
    out.unlink()
    assert main(["import", str(fog), "-o", str(out), "--strict"]) == 1
    assert "(--strict)" in capsys.readouterr().err and not out.exists()
    assert main(["run", str(fog), "--strict", "-o", str(tmp_path / "f.png")]) == 1


def test_capture_keeps_apitrace_call_numbers(tmp_path, capsys):
    """A capture run directly numbers its calls as ``apitrace dump`` does, so a call set
    means the same call to both tools: the snapshot after call 1392 (glXSwapBuffers) is
    glretrace's snapshot 0000001392.png."""
    import numpy as np
    from PIL import Image
    snaps = tmp_path / "snaps"
    assert main(["run", str(GEARS), "--snapshot", "1392", str(snaps)]) == 0
    ours = np.asarray(Image.open(snaps / "call_001392.png").convert("RGB"), np.int16)
    ref = np.asarray(Image.open(HERE / "glxgears.llvmpipe" / "0000001392.png").convert("RGB"),
                     np.int16)
    assert np.abs(ours - ref).max() <= 1
    capsys.readouterr()
    assert main(["dump", str(GEARS)]) == 0
    out = capsys.readouterr().out
    assert "SwapBuffers(); // [1370]" in out and "glCallList(1); // [1379]" in out


def test_zstd_container(tmp_path):
    """apitrace 12 also writes zstd (lib/trace/trace_file_zstd.cpp); Debian's 11.1 cannot
    repack to it, so the stream is compressed here."""
    payload = read_payload(GEARS)
    p = tmp_path / "gears.zstd.trace"
    p.write_bytes(bytes(cramjam.zstd.compress(payload)))
    assert read_payload(p) == payload


def test_tools_take_captures(tmp_path, capsys):
    """probe, dump --state, explain and test read a capture where they read a trace."""
    import shutil
    assert main(["probe", str(GEARS), "--pixel", "40,70", "--frame", "1"]) == 0
    out = capsys.readouterr().out
    assert "draw #1379 glEnd" in out          # apitrace's number of the glCallList
    da = HERE / "draw-arrays-start.trace"
    assert main(["dump", "--state", "--calls", "draw", str(da)]) == 0
    assert "=== call 19: glDrawArrays" in capsys.readouterr().out   # apitrace dump: 19
    assert main(["explain", str(HERE / "texenv-combine.trace")]) == 0
    assert "unit 0:" in capsys.readouterr().out
    shutil.copy(da, tmp_path / "da.trace")
    (tmp_path / "expectations.toml").write_text(
        '["da.trace"]\nframe.last = { mode = "exact", sha256 = "0" }\n')
    assert main(["test", str(tmp_path), "--update"]) == 0
    assert main(["test", str(tmp_path)]) == 0


def test_frames_selection_on_a_capture_that_reads_back(tmp_path):
    """piglit's tests never swap: their frames end at readbacks, and --frames counts those."""
    cap = HERE / "dlist-materials.trace"
    out = tmp_path / "dm.trace"
    assert main(["import", str(cap), "-o", str(out), "--frames", "1-2"]) == 0
    part = tv.run(tv.load(out)).frames
    full = tv.run(tv.load(cap)).frames
    assert len(full) == 3 and len(part) == 2
    assert all((a == b).all() for a, b in zip(part, full[1:]))
