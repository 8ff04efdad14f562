"""``tracevm dump --state`` and ``tracevm diff-state``: the whole device state by name at
each draw (or each selected call), as text or JSON, and the differences between two
traces' states at matching draws.

The state is ``device.state_snapshot()`` (symbolic names from the spec tables, so a D3D
stage reads ``D3DTSS_COLOROP = D3DTOP_MODULATE`` rather than apitrace's raw ``4``,
ecosystem.md §1). Each snapshot record adds the call, its source position, the frame, and
the combiner program of the draw as equations (:mod:`.explain`), which makes a D3D and a GL
trace of the same technique comparable with ``diff-state``.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import json
import sys
from typing import Optional

from .callset import CallSet, CallSetError, call_kinds
from ..errors import TraceError


@dataclass
class Snapshot:
    """The state at one call. ``draw`` is the index of the draw among the trace's draws
    (None for a selected non-draw call); ``program`` the combiner equations (draws only)."""

    call: int
    name: str = ""
    span: Optional[str] = None
    frame: int = 0
    draw: Optional[int] = None
    state: dict = field(default_factory=dict)
    program: list = field(default_factory=list)
    raster: list = field(default_factory=list)
    # the program in one spelling for both APIs (explain.program_lines(neutral=True))
    neutral: list = field(default_factory=list)

    def to_json(self) -> dict:
        return {"call": self.call, "name": self.name, "span": self.span, "frame": self.frame,
                "draw": self.draw, "program": self.program, "raster": self.raster,
                "state": self.state}


def _jsonable(v):
    """Snapshots are plain data; convert the odd tuple/numpy/object defensively."""
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    try:
        import numpy as np

        if isinstance(v, np.ndarray):
            return _jsonable(v.tolist())
        if isinstance(v, np.generic):
            return v.item()
    except ImportError:  # pragma: no cover
        pass
    return str(v)


class StateCollector:
    """Observer: snapshots at every draw (``callset`` None) or at the selected calls --
    a selected draw is captured as the pipeline receives it, any other selected call right
    after it executed."""

    def __init__(self, callset: Optional[CallSet] = None):
        self.callset = callset
        self.snapshots: list = []
        self.frame = 0
        self.draws = 0
        self._pending: list = []
        self._taken: set = set()
        self._device = None

    def on_draw(self, call_no, draw, device):
        self._device = device
        idx = self.draws
        self.draws += 1
        if self.callset is not None and not self.callset.contains(call_no, {"draw"}):
            return
        from .explain import program_lines, raster_lines

        snap = Snapshot(call=call_no, span=str(draw.span) if draw.span is not None else None,
                        frame=self.frame, draw=idx, state=_jsonable(device.state_snapshot()),
                        program=program_lines(draw.program, draw.api),
                        neutral=program_lines(draw.program, draw.api, neutral=True),
                        raster=[" ".join(x.split()) for x in raster_lines(draw.raster)])
        self.snapshots.append(snap)
        self._pending.append(snap)
        self._taken.add(call_no)

    def on_frame(self, frame_no, call_no, image):
        if self.callset is not None and self.callset.selects_frame_end(call_no) \
                and call_no not in self._taken:
            dev = self._device
            if dev is not None:
                self.snapshots.append(Snapshot(call=call_no, name=f"(end of frame {frame_no})",
                                               frame=frame_no, state=_jsonable(dev.state_snapshot())))
                self._taken.add(call_no)
        self.frame = frame_no + 1

    def on_call(self, call_no, name, args, span, device):
        self._device = device
        for s in self._pending:
            s.name = name
        self._pending.clear()
        if self.callset is None or call_no in self._taken:
            return
        if self.callset.contains(call_no, call_kinds(name, is_draw=False) - {"frame"}):
            self.snapshots.append(Snapshot(
                call=call_no, name=name, span=str(span) if span is not None else None,
                frame=self.frame, state=_jsonable(device.state_snapshot())))


def collect(trace: str, callset: Optional[CallSet] = None, size=None,
            backend: Optional[str] = None, warnings: Optional[list] = None, **run_kw) -> list:
    """Run ``trace`` and return its :class:`Snapshot` list (``run_kw`` go to
    ``tracevm.api.run``; the run's API warnings are appended to ``warnings``)."""
    import tracevm.api as tv

    col = StateCollector(callset)
    kw = dict(run_kw)
    kw["observer"] = col
    if size:
        kw["size"] = size
    if backend:
        kw["backend"] = backend
    res = tv.run(trace, **kw)
    if warnings is not None:
        warnings.extend(res.warnings)
    return col.snapshots


def print_warnings(diags) -> None:
    """API-level warnings of a run go to stderr, as ``tracevm run`` prints them."""
    for d in diags:
        print(d.format(), file=sys.stderr)


# ---------------------------------------------------------------- text formatting

_SECTION_TITLES = {
    "stages": "texture stages", "render_states": "render states", "textures": "textures",
    "transforms": "transforms", "lights": "lights", "material": "material",
    "viewport": "viewport", "units": "texture units", "enables": "enables",
    "blend": "blend", "alpha_test": "alpha test", "depth": "depth", "matrices": "matrices",
    "light_model": "light model", "cull": "cull",
}


def fmt_value(v) -> str:
    """A scalar or a short list, compactly: floats with up to 6 significant digits."""
    if isinstance(v, bool):
        return "TRUE" if v else "FALSE"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(fmt_value(x) for x in v) + ")"
    if v is None:
        return "none"
    return str(v)


def _is_matrix(v) -> bool:
    return isinstance(v, list) and len(v) == 16 and all(isinstance(x, (int, float)) for x in v)


def _cascade_end(stages: list) -> Optional[int]:
    """Index of the first stage whose COLOROP is DISABLE (semantics.md §1.4)."""
    for i, st in enumerate(stages):
        if isinstance(st, dict) and st.get("D3DTSS_COLOROP") == "D3DTOP_DISABLE":
            return i
    return None


def _unit_disabled(unit) -> bool:
    # A GL unit with no texture target enabled passes the colour through (GL 1.5 §3.8.15).
    return isinstance(unit, dict) and "enables" in unit and not unit["enables"]


def _kv_block(d: dict, indent: str) -> list:
    out = []
    scalars = [(k, v) for k, v in d.items() if not isinstance(v, dict) and not _is_matrix(v)
               and not (isinstance(v, list) and v and isinstance(v[0], dict))]
    width = max((len(str(k)) for k, _ in scalars), default=0)
    for k, v in d.items():
        if isinstance(v, dict):
            out.append(f"{indent}{k}:")
            out.extend(_kv_block(v, indent + "  "))
        elif _is_matrix(v):
            out.append(f"{indent}{k}:")
            for r in range(4):
                out.append(f"{indent}  [" + " ".join(f"{float(x):9.4g}" for x in v[4 * r:4 * r + 4]) + " ]")
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            out.append(f"{indent}{k}:")
            for i, x in enumerate(v):
                out.append(f"{indent}  [{i}]:")
                out.extend(_kv_block(x, indent + "    "))
        else:
            out.append(f"{indent}{str(k):<{width}} = {fmt_value(v)}")
    return out


def format_state(state: dict, all_stages: bool = False) -> list:
    """Lines of one device snapshot (see module doc). Stages after the D3D cascade ends
    and GL units with texturing disabled are summarised unless ``all_stages``."""
    out = []
    api = state.get("api", "?")
    out.append(f"api: {api}")
    for key, val in state.items():
        if key == "api":
            continue
        title = _SECTION_TITLES.get(key, key)
        if key == "stages" and isinstance(val, list):
            end = _cascade_end(val)
            out.append(f"{title}:")
            for i, st in enumerate(val):
                if not all_stages and end is not None and i > end:
                    out.append(f"  stages {i}-{len(val) - 1}: not reached (the cascade ends at "
                               f"stage {end}, COLOROP = D3DTOP_DISABLE)")
                    break
                out.append(f"  stage {i}:")
                out.extend(_kv_block(st, "    "))
        elif key == "units" and isinstance(val, list):
            out.append(f"{title}:")
            off = []
            for i, u in enumerate(val):
                if not all_stages and _unit_disabled(u):
                    off.append(i)
                    continue
                out.append(f"  unit {i}:")
                out.extend(_kv_block(u, "    "))
            if off:
                out.append("  units " + ", ".join(str(i) for i in off)
                           + ": texturing disabled (colour passes through)")
        elif key == "textures" and isinstance(val, list):
            out.append(f"{title}:")
            for i, t in enumerate(val):
                out.append(f"  stage {i}: {fmt_value(t)}")
        elif isinstance(val, dict):
            if not val:
                out.append(f"{title}: (none)")
                continue
            out.append(f"{title}:")
            out.extend(_kv_block(val, "  "))
        elif isinstance(val, list) and not val:
            out.append(f"{title}: (none)")
        elif _is_matrix(val) or (isinstance(val, list) and val and isinstance(val[0], dict)):
            out.extend(_kv_block({title: val}, ""))
        else:
            out.append(f"{title}: {fmt_value(val)}")
    return out


def format_snapshot(s: Snapshot, all_stages: bool = False) -> str:
    # Draws are named by their call number everywhere ("draw #42" in probe); the
    # position among the trace's draws is what diff-state pairs by.
    where = f" at {s.span}" if s.span else ""
    kind = f"draw {s.draw}, " if s.draw is not None else ""
    lines = [f"=== call {s.call}: {s.name}{where} ({kind}frame {s.frame}) ==="]
    if s.program:
        lines.append("combiner:")
        lines.extend("  " + x for x in s.program)
        lines.extend("  " + x for x in s.raster)
    lines.extend(format_state(s.state, all_stages))
    return "\n".join(lines)


def format_snapshots(snaps, all_stages: bool = False) -> str:
    return "\n\n".join(format_snapshot(s, all_stages) for s in snaps)


def snapshots_json(trace: str, snaps) -> str:
    return json.dumps({"trace": trace, "snapshots": [s.to_json() for s in snaps]}, indent=2)


# ---------------------------------------------------------------- diff


def flatten(v, prefix: str = "") -> dict:
    """Nested dicts/lists -> ``{"stages[1].D3DTSS_ALPHAOP": value}``; matrices and short
    scalar lists stay whole values."""
    out = {}
    if isinstance(v, dict):
        for k, x in v.items():
            out.update(flatten(x, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(v, list) and v and any(isinstance(x, (dict, list)) for x in v):
        for i, x in enumerate(v):
            out.update(flatten(x, f"{prefix}[{i}]"))
    else:
        out[prefix] = v
    return out


_ABSENT = object()


def diff_states(a: dict, b: dict) -> list:
    """``[(path, value_a, value_b)]`` for every path whose value differs (a path only one
    side has shows ``<absent>`` on the other), in A's order then B's extras."""
    fa, fb = flatten(a), flatten(b)
    out = []
    for k, va in fa.items():
        vb = fb.get(k, _ABSENT)
        if vb is _ABSENT or not _same(va, vb):
            out.append((k, va, "<absent>" if vb is _ABSENT else vb))
    for k, vb in fb.items():
        if k not in fa:
            out.append((k, "<absent>", vb))
    return out


def _same(x, y) -> bool:
    if isinstance(x, float) or isinstance(y, float):
        try:
            return float(x) == float(y)
        except (TypeError, ValueError):
            return False
    return x == y


def diff_snapshot_lists(sa: list, sb: list, program_only: bool = False) -> dict:
    """Pair snapshots by position (draw k with draw k) and diff each pair. Returns
    ``{"pairs": [{"a": call, "b": call, "a_span", "b_span", "diffs": [...]}], "extra_a":
    [calls], "extra_b": [calls]}``. Across APIs the device states share nothing, so the
    program equations are compared in one neutral (GL) naming."""
    pairs = []
    for x, y in zip(sa, sb):
        cross = x.state.get("api") != y.state.get("api")
        if cross:
            pa, pb = _neutral(x), _neutral(y)
        else:
            pa, pb = x.program, y.program
        da = {"combiner": pa, "raster": x.raster}
        db = {"combiner": pb, "raster": y.raster}
        if not program_only and not cross:
            da["state"] = x.state
            db["state"] = y.state
        diffs = diff_states(_program_dict(da), _program_dict(db))
        pairs.append({"a": x.call, "b": y.call, "a_span": x.span, "b_span": y.span,
                      "draw": x.draw, "diffs": [list(d) for d in diffs], "cross_api": cross})
    return {"pairs": pairs, "extra_a": [s.call for s in sa[len(sb):]],
            "extra_b": [s.call for s in sb[len(sa):]]}


def _program_dict(d: dict) -> dict:
    # Equations compare line by line, keyed by what they define ("stage 1: alpha").
    out = {}
    for key in ("combiner", "raster"):
        keyed = {}
        for ln in d.get(key) or []:
            k = _line_key(ln)
            while k in keyed:  # e.g. two "tex2 *= ..." lines
                k += "'"
            keyed[k] = ln.split(" = ", 1)[1] if " = " in ln else ln
        out[key] = keyed
    if "state" in d:
        out["state"] = d["state"]
    return out


def _line_key(line: str) -> str:
    head = line.split(" = ", 1)[0] if " = " in line else line.split(":", 1)[0]
    return " ".join(head.split())


def _neutral(s: Snapshot) -> list:
    # The collector keeps the program in neutral spelling; snapshots built elsewhere only
    # have the trace's own names, so map D3D's to GL's line by line.
    if s.neutral:
        return s.neutral
    if s.state.get("api") != "d3d":
        return [("stage " + ln[len("unit "):]) if ln.startswith("unit ") else ln for ln in s.program]
    rep = (("diffuse", "primary"), ("specular:", "color sum:"), ("specular", "secondary"),
           ("cur.", "prev."), ("tfactor", "envcolor"))
    out = []
    for ln in s.program:
        for a, b in rep:
            ln = ln.replace(a, b)
        out.append(ln)
    return out


def format_diff(result: dict, name_a: str, name_b: str) -> str:
    lines = [f"--- {name_a}", f"+++ {name_b}"]
    differing = 0
    for p in result["pairs"]:
        where_a = f"call {p['a']}" + (f" ({p['a_span']})" if p["a_span"] else "")
        where_b = f"call {p['b']}" + (f" ({p['b_span']})" if p["b_span"] else "")
        label = f"draw {p['draw']}" if p["draw"] is not None else "snapshot"
        if not p["diffs"]:
            lines.append(f"{label}: {where_a} | {where_b}: identical")
            continue
        differing += 1
        note = " (different APIs: comparing the combiner program and output state)" \
            if p["cross_api"] else ""
        lines.append(f"{label}: {where_a} | {where_b}{note}")
        for path, va, vb in p["diffs"]:
            lines.append(f"  {path}: {fmt_value(va)} -> {fmt_value(vb)}")
    if result["extra_a"]:
        lines.append(f"only in {name_a}: {len(result['extra_a'])} more at calls "
                     + ", ".join(map(str, result["extra_a"][:20])))
    if result["extra_b"]:
        lines.append(f"only in {name_b}: {len(result['extra_b'])} more at calls "
                     + ", ".join(map(str, result["extra_b"][:20])))
    n = len(result["pairs"])
    lines.append(f"{differing} of {n} matching snapshot(s) differ")
    return "\n".join(lines)


# ---------------------------------------------------------------- command line


def _add_common(parser) -> None:
    from .golden import add_run_options

    add_run_options(parser)


def add_dump_state_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``tracevm dump --state`` (adds TRACE if the parser has none)."""
    if not any(a.dest == "trace" for a in parser._actions):
        parser.add_argument("trace", metavar="TRACE")
    if "--state" not in parser._option_string_actions:
        parser.add_argument("--state", action="store_true",
                            help="dump the whole device state at each draw (or --calls)")
    if "--json" not in parser._option_string_actions:
        parser.add_argument("--json", action="store_true", help="JSON instead of text")
    if "--calls" not in parser._option_string_actions:
        parser.add_argument("--calls", default=None, metavar="CALLSET",
                            help="calls to dump at (e.g. 10, 0-100/draw, frame, @file); "
                                 "default: every draw")
    parser.add_argument("--all-stages", action="store_true",
                        help="also list stages after the D3D cascade ends and disabled GL units")
    _add_common(parser)


def add_diff_state_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``tracevm diff-state A B``."""
    parser.add_argument("trace_a", metavar="A")
    parser.add_argument("trace_b", metavar="B")
    parser.add_argument("--calls", default=None, metavar="CALLSET",
                        help="compare at these calls of each trace (paired in order); default: draws")
    parser.add_argument("--program-only", action="store_true",
                        help="compare only the combiner program and output state")
    parser.add_argument("--json", action="store_true", help="JSON instead of text")
    _add_common(parser)


def _callset(args) -> Optional[CallSet]:
    text = getattr(args, "calls", None)
    if not text:
        return None
    return CallSet.parse(text)


def _run_kw(args) -> dict:
    from .golden import run_options

    return run_options(args)


def _options(args: argparse.Namespace, command: str):
    """(call set, run options) from the command line, or None after printing the usage
    error (a bad call set or size)."""
    try:
        return _callset(args), _run_kw(args)
    except (CallSetError, ValueError) as e:
        print(f"tracevm {command}: error: {e}", file=sys.stderr)
        return None


def cmd_dump_state(args: argparse.Namespace) -> int:
    """``tracevm dump --state``: 0 on success, 1 on a trace error, 2 on a bad call set."""
    from .explain import report_error

    opts = _options(args, "dump")
    if opts is None:
        return 2
    cs, kw = opts
    warns: list = []
    try:
        snaps = collect(args.trace, cs, warnings=warns, **kw)
    except (TraceError, OSError) as e:
        return report_error(e)
    print_warnings(warns)
    if getattr(args, "json", False):
        print(snapshots_json(args.trace, snaps))
    elif not snaps:
        print("(no draws)" if cs is None else f"(no call selected by {cs.text!r})")
    else:
        print(format_snapshots(snaps, getattr(args, "all_stages", False)))
    return 0


def cmd_diff_state(args: argparse.Namespace) -> int:
    """``tracevm diff-state A B``: prints the differences; 0 on success (whether or not
    the states differ), 1 on a trace error, 2 on a bad call set."""
    from .explain import report_error

    opts = _options(args, "diff-state")
    if opts is None:
        return 2
    cs, kw = opts
    warns: list = []
    try:
        sa = collect(args.trace_a, cs, warnings=warns, **kw)
        sb = collect(args.trace_b, cs, warnings=warns, **kw)
    except (TraceError, OSError) as e:
        return report_error(e)
    print_warnings(warns)
    res = diff_snapshot_lists(sa, sb, getattr(args, "program_only", False))
    if getattr(args, "json", False):
        print(json.dumps({"a": args.trace_a, "b": args.trace_b, **_jsonable(res)}, indent=2))
    else:
        print(format_diff(res, args.trace_a, args.trace_b))
    return 0
