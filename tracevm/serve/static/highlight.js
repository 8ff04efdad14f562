// tracevm workbench: syntax highlighting of trace text, with the checker's diagnostics
// marked at their line and column. Plain JavaScript, no dependencies: the page draws this
// HTML into a <pre> under a transparent <textarea> (the usual overlay technique).
"use strict";

const TraceHighlight = (() => {
  const KEYWORDS = new Set(["for", "while", "if", "else", "return", "do", "break", "continue",
    "sizeof", "const", "static", "struct", "unsigned", "signed"]);
  const TYPES = /^(void|int|float|double|char|long|short|bool|BOOL|DWORD|WORD|BYTE|UINT|ULONG|LONG|HRESULT|FLOAT|D3D[A-Z0-9_]*|LP[A-Z0-9_]+|GL(u?int|float|double|enum|boolean|ubyte|byte|short|ushort|sizei|bitfield|void|clampf)|TV[A-Z0-9_]+)$/;
  const CONST = /^(D3D[A-Z0-9_]*_[A-Z0-9_]+|GL_[A-Z0-9_]+|D3DX?[A-Z0-9]+_[A-Z0-9_]+|NULL|TRUE|FALSE|true|false)$/;
  // one regular expression, alternatives in priority order; group index = token kind
  const TOKEN = /(\/\/.*)|(\/\*)|("(?:[^"\\\n]|\\.)*"?)|(0[xX][0-9a-fA-F]+[uUlL]*|(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?[fFuUlL]*)|([A-Za-z_]\w*)/g;

  function escapeHtml(s) {
    return s.replace(/[&<>"]/g, c => ({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;"})[c]);
  }

  function classifyWord(word, rest) {
    if (KEYWORDS.has(word)) return "keyword";
    if (/^tv[A-Z]/.test(word)) return "host";
    if (CONST.test(word)) return "const";
    if (TYPES.test(word)) return "type";
    if (/^\s*\(/.test(rest)) return "call";
    return null;
  }

  // Tokens of one line: [start, end, kind]; `inComment` carries a /* */ across lines.
  function lineTokens(line, state) {
    const out = [];
    let i = 0;
    if (state.inComment) {
      const end = line.indexOf("*/");
      if (end < 0) { out.push([0, line.length, "comment"]); return out; }
      out.push([0, end + 2, "comment"]);
      i = end + 2;
      state.inComment = false;
    }
    const pre = /^\s*#\s*\w+/.exec(line);
    if (pre && i === 0) { out.push([0, pre[0].length, "pre"]); i = pre[0].length; }
    TOKEN.lastIndex = i;
    let m;
    while ((m = TOKEN.exec(line)) !== null) {
      const s = m.index, e = s + m[0].length;
      if (m[1] !== undefined) out.push([s, e, "comment"]);
      else if (m[2] !== undefined) {
        const end = line.indexOf("*/", e);
        if (end < 0) { out.push([s, line.length, "comment"]); state.inComment = true; break; }
        out.push([s, end + 2, "comment"]);
        TOKEN.lastIndex = end + 2;
      } else if (m[3] !== undefined) out.push([s, e, "string"]);
      else if (m[4] !== undefined) out.push([s, e, "number"]);
      else if (m[5] !== undefined) {
        const k = classifyWord(m[5], line.slice(e, e + 8));
        if (k) out.push([s, e, k]);
      }
      if (m[0].length === 0) TOKEN.lastIndex++;
    }
    return out;
  }

  // marks: [{line, col, endLine, endCol, severity, message}] with 1-based positions.
  // Returns the HTML of the whole text (one string) for the overlay <pre>.
  function render(text, marks) {
    const lines = text.split("\n");
    const byLine = new Map();
    for (const mk of marks || []) {
      const last = Math.max(mk.endLine || mk.line, mk.line);
      for (let ln = mk.line; ln <= last && ln <= lines.length; ln++) {
        const len = lines[ln - 1].length;
        let s = ln === mk.line ? mk.col - 1 : 0;
        let e = ln === last ? (mk.endCol || mk.col + 1) - 1 : len;
        s = Math.max(0, Math.min(s, len));
        e = Math.max(s, Math.min(e, len));
        if (e === s) {   // an empty range (end of line): mark one character, or a space
          if (s < len) e = s + 1; else { s = Math.max(0, len - 1); e = len; }
        }
        if (!byLine.has(ln)) byLine.set(ln, []);
        byLine.get(ln).push([s, e, mk.severity, mk.message, e === s]);
      }
    }
    const state = {inComment: false};
    const html = [];
    for (let n = 0; n < lines.length; n++) {
      const line = lines[n];
      const toks = lineTokens(line, state);
      const dm = byLine.get(n + 1) || [];
      html.push(renderLine(line, toks, dm));
    }
    return html.join("\n") + "\n";
  }

  function renderLine(line, toks, dm) {
    if (!dm.length && !toks.length) return escapeHtml(line);
    // cut the line at every token and mark boundary; each piece gets its token class and
    // the marks covering it
    const cuts = new Set([0, line.length]);
    for (const t of toks) { cuts.add(t[0]); cuts.add(t[1]); }
    for (const d of dm) { cuts.add(d[0]); cuts.add(d[1]); }
    const pts = [...cuts].sort((a, b) => a - b);
    let out = "";
    let ti = 0;
    for (let k = 0; k + 1 < pts.length; k++) {
      const s = pts[k], e = pts[k + 1];
      if (e <= s) continue;
      while (ti < toks.length && toks[ti][1] <= s) ti++;
      const tk = ti < toks.length && toks[ti][0] <= s && toks[ti][1] >= e ? toks[ti][2] : null;
      let piece = escapeHtml(line.slice(s, e));
      if (tk) piece = `<span class="tk-${tk}">${piece}</span>`;
      const cover = dm.filter(d => d[0] <= s && d[1] >= e);
      if (cover.length) {
        const sev = cover.some(d => d[2] === "error") ? "error" : "warning";
        piece = `<span class="diag ${sev}">${piece}</span>`;
      }
      out += piece;
    }
    return out;
  }

  return {render, lineTokens, escapeHtml};
})();
