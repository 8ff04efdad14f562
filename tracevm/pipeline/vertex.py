"""Vertex processing: transforms, the viewport mapping, D3D and GL lighting, texture
coordinate selection and texture matrices.

All per-vertex data is float64 ``(n, k)`` (vertex counts are small next to fragment
counts; float64 keeps transforms and the homogeneous clip exact enough that shared
edges snap to the same fixed-point positions in every pass).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .texgen import generate


# ---------------------------------------------------------------------------------------
# positions
# ---------------------------------------------------------------------------------------
@dataclass
class ScreenMap:
    """screen = alpha + beta * (clip / w) per axis, for x, y (screen rows, y down) and z.

    D3D: x_s = X + (1 + x/w) W/2, y_s = Y + (1 - y/w) H/2, z_s = minz + z/w (maxz - minz).
    GL:  x_s = X + (1 + x/w) W/2, y_win = Y + (1 + y/w) H/2, y_s = H_rt - y_win,
         z_s = n + (f - n)(z/w + 1)/2 (GL 1.5 §2.11.1).
    Pretransformed (XYZRHW) vertices use the identity map on pseudo-clip coordinates
    (x_s w, y_s w, z w, w)."""

    ax: float
    bx: float
    ay: float
    by: float
    az: float
    bz: float
    c: float            # pixel-centre offset: 0 (D3D) or 0.5 (GL)
    scissor: tuple      # (i0, j0, i1, j1) inclusive pixel range of the viewport

    def apply(self, clip: np.ndarray):
        """clip (m, 4) -> xs, ys, zs, invw (m,) float64 (w must be > 0)."""
        invw = 1.0 / clip[:, 3]
        xs = self.ax + self.bx * (clip[:, 0] * invw)
        ys = self.ay + self.by * (clip[:, 1] * invw)
        zs = self.az + self.bz * (clip[:, 2] * invw)
        return xs, ys, zs, invw


def screen_map(vs, rt_width: int, rt_height: int, pretransformed: bool) -> ScreenMap:
    api = vs.api
    c = 0.5 if api == "gl" else 0.0
    vx, vy, vw, vh, z0, z1 = (float(v) for v in vs.viewport)
    if api == "gl":
        top = rt_height - vy - vh          # the viewport's top row in screen orientation
    else:
        top = vy
    # pixels whose sample point (i + c, j + c) lies inside the viewport rectangle
    i0 = max(0, math.ceil(vx - c))
    i1 = min(rt_width - 1, math.ceil(vx + vw - c) - 1)
    j0 = max(0, math.ceil(top - c))
    j1 = min(rt_height - 1, math.ceil(top + vh - c) - 1)
    box = getattr(vs, "scissor_box", None)
    if box is not None:
        # the scissor test (GL 1.5 §4.1.2): window x in [bx, bx + bw), y in [by, by + bh);
        # rows are counted from the top here
        bx, by, bw, bh = box
        i0, i1 = max(i0, bx), min(i1, bx + bw - 1)
        j0, j1 = max(j0, rt_height - (by + bh)), min(j1, rt_height - by - 1)
    scissor = (i0, j0, i1, j1)
    if pretransformed:
        return ScreenMap(0.0, 1.0, 0.0, 1.0, 0.0, 1.0, c, scissor)
    if api == "gl":
        return ScreenMap(vx + vw / 2, vw / 2, rt_height - vy - vh / 2, -vh / 2,
                         z0 + (z1 - z0) / 2, (z1 - z0) / 2, c, scissor)
    return ScreenMap(vx + vw / 2, vw / 2, vy + vh / 2, -vh / 2, z0, z1 - z0, c, scissor)


def clip_positions(vertices, vs) -> np.ndarray:
    """(n, 4) float64 homogeneous clip coordinates. Object positions: P @ MV @ v.
    Pretransformed: pseudo-clip (x_s w, y_s w, z w, w) with w = 1/rhw, so clipping and
    perspective-correct interpolation treat them like any other vertex (an rhw of 0 --
    meaningless -- is taken as 1)."""
    pos = np.asarray(vertices.position, np.float64)
    if vertices.pretransformed:
        rhw = pos[:, 3].copy()
        rhw[~np.isfinite(rhw) | (rhw == 0.0)] = 1.0
        w = 1.0 / rhw
        return np.stack([pos[:, 0] * w, pos[:, 1] * w, pos[:, 2] * w, w], axis=1)
    m = np.asarray(vs.projection, np.float64) @ np.asarray(vs.modelview, np.float64)
    return pos @ m.T


# ---------------------------------------------------------------------------------------
# texture coordinates
# ---------------------------------------------------------------------------------------
def texcoords(vertices, vs, units, used) -> dict:
    """{unit: (n, 4) float64 (s, t, r, q)} for the units in ``used``: the unit's
    coordinate set, with generated components replaced (VertexState.texgen), times its
    texture matrix (column-vector) when one is set."""
    out = {}
    n = vertices.count
    for u in sorted(used):
        cs = units[u].coord_set if u < len(units) and units[u] is not None else u
        tcs = vertices.texcoords
        if cs is not None and 0 <= cs < len(tcs) and tcs[cs] is not None:
            tc = np.asarray(tcs[cs], np.float64)
        else:
            tc = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (n, 1))
        tg = vs.texgen[u] if u < len(getattr(vs, "texgen", ())) else None
        if tg is not None:
            tc = generate(vertices, vs, tg, tc)     # before the texture matrix (§2.11.4)
        m = vs.texture_matrices[u] if u < len(vs.texture_matrices) else None
        if m is not None:
            tc = tc @ np.asarray(m, np.float64).T
        out[u] = tc
    return out


# ---------------------------------------------------------------------------------------
# lighting
# ---------------------------------------------------------------------------------------
def _normalize(v: np.ndarray) -> np.ndarray:
    n = np.sqrt(np.einsum("ij,ij->i", v, v))
    n = np.where(n > 0.0, n, 1.0)
    return v / n[:, None]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def _rgba(v) -> np.ndarray:
    a = np.asarray(v, np.float64).reshape(-1)
    if a.size == 3:
        a = np.append(a, 1.0)
    return a[:4]


def _normals(vertices) -> np.ndarray:
    if vertices.normal is not None:
        return np.asarray(vertices.normal, np.float64).reshape(-1, 3)
    # GL's initial current normal (GL 1.5 §2.7) when none was given
    return np.tile(np.array([0.0, 0.0, 1.0]), (vertices.count, 1))


def light_d3d(vertices, vs):
    """DX6/7 fixed-function lighting (DX7 SDK "Mathematics of Lighting"), in world space.

    Returns (diffuse (n, 4), specular (n, 4)) float64 in [0, 1]:
      diffuse  = Me + Ma*(Ga + sum Att*Spot*La) + Md * sum Att*Spot*max(N.L, 0)*Ld,
                 alpha = the diffuse material alpha;
      specular = Ms * sum Att*Spot*max(N.H, 0)^P * Ls  (only with SPECULARENABLE),
                 alpha kept from the vertex specular (it is the fog factor in D3D).
    Normals are always normalised: Wine forces NORMALIZENORMALS on pre-DX7 devices
    (semantics.md §1.5, [W-dd]). Material colour sources follow DX7's defaults with
    COLORVERTEX TRUE: a vertex diffuse replaces the material diffuse (D3DMCS_COLOR1), a
    vertex specular the material specular (D3DMCS_COLOR2); ambient and emissive come from
    the material."""
    L = vs.lighting
    n = vertices.count
    mat = L.material
    if mat is None:
        from .drawcall import D3DMaterial
        mat = D3DMaterial()
    world = np.eye(4) if L.world is None else np.asarray(L.world, np.float64)
    pos = np.asarray(vertices.position, np.float64)
    pw = pos @ world.T
    wq = np.where(pw[:, 3] != 0.0, pw[:, 3], 1.0)
    P = pw[:, :3] / wq[:, None]
    w3 = world[:3, :3]
    try:
        nmat = np.linalg.inv(w3).T
    except np.linalg.LinAlgError:
        nmat = w3
    N = _normalize(_normals(vertices) @ nmat.T)

    md = np.tile(_rgba(mat.diffuse), (n, 1))
    if vertices.has_color:
        md = np.asarray(vertices.color, np.float64)
    ms = np.tile(_rgba(mat.specular), (n, 1))
    if vertices.has_specular:
        ms = np.asarray(vertices.specular, np.float64)
    ma = _rgba(mat.ambient)
    me = _rgba(mat.emissive)

    if L.local_viewer:
        V = _normalize(np.asarray(L.eye_position, np.float64)[None, :] - P)
    else:
        # Non-local viewer: a constant direction towards the viewer (the camera's -z in
        # D3D's left-handed view space), as Wine's GL-based pipeline does. The view
        # matrix is modelview @ world^-1 (column-vector form).
        try:
            view = np.asarray(vs.modelview, np.float64) @ np.linalg.inv(world)
            fwd = view[2, :3]
            fwd = fwd / (np.linalg.norm(fwd) or 1.0)
        except np.linalg.LinAlgError:
            fwd = np.array([0.0, 0.0, 1.0])
        V = np.tile(-fwd, (n, 1))

    amb = np.zeros((n, 3))
    dif = np.zeros((n, 3))
    spe = np.zeros((n, 3))
    for lt in L.lights:
        if lt.type == "directional":
            Ld = _normalize(-np.asarray(lt.direction, np.float64)[None, :].repeat(n, 0))
            att = np.ones(n)
        else:
            D = np.asarray(lt.position, np.float64)[None, :] - P
            d = np.sqrt(_dot(D, D))
            Ld = D / np.where(d > 0.0, d, 1.0)[:, None]
            a0, a1, a2 = (float(x) for x in lt.attenuation)
            den = a0 + a1 * d + a2 * d * d
            with np.errstate(divide="ignore", invalid="ignore"):
                att = np.where(den > 0.0, 1.0 / np.where(den > 0.0, den, 1.0), 0.0)
            att = np.where(d <= float(lt.range), att, 0.0)   # range cut-off
            if lt.type == "spot":
                sdir = np.asarray(lt.direction, np.float64)
                sdir = sdir / (np.linalg.norm(sdir) or 1.0)
                rho = -(Ld @ sdir)
                ct = math.cos(float(lt.theta) / 2.0)
                cp = math.cos(float(lt.phi) / 2.0)
                with np.errstate(divide="ignore", invalid="ignore"):
                    frac = np.clip((rho - cp) / (ct - cp) if ct != cp else np.ones(n), 0.0, 1.0)
                mid = frac ** float(lt.falloff)
                spot = np.where(rho > ct, 1.0, np.where(rho <= cp, 0.0, mid))
                att = att * spot
        ndl = _dot(N, Ld)
        amb += att[:, None] * np.asarray(lt.ambient, np.float64)[None, :3]
        dif += (att * np.maximum(ndl, 0.0))[:, None] * np.asarray(lt.diffuse, np.float64)[None, :3]
        if L.specular:
            H = _normalize(Ld + V)
            ndh = np.maximum(_dot(N, H), 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                p = np.power(ndh, float(mat.power))
            # no highlight on surfaces facing away from the light (Wine/Mesa: N.L > 0)
            p = np.where(ndl > 0.0, p, 0.0)
            spe += (att * p)[:, None] * np.asarray(lt.specular, np.float64)[None, :3]

    Ga = _rgba(L.ambient)[:3]
    diffuse = np.empty((n, 4))
    diffuse[:, :3] = me[None, :3] + ma[None, :3] * (Ga[None, :] + amb) + md[:, :3] * dif
    diffuse[:, 3] = md[:, 3]
    specular = np.asarray(vertices.specular, np.float64).copy()
    if L.specular:
        specular[:, :3] = ms[:, :3] * spe
    return np.clip(diffuse, 0.0, 1.0), np.clip(specular, 0.0, 1.0)


def _gl_material_arrays(mat, vertices, color_material, n, side="front"):
    """Material colours as (n, 4) arrays -- the vertices' own when glMaterial changed
    them inside glBegin/glEnd -- with GL colour material substituting the current colour
    for the tracked property (GL 1.5 §2.14.3)."""
    col = np.asarray(vertices.color, np.float64)
    per_vertex = (getattr(vertices, "materials", None) or {}).get(side)
    props = {}
    for name in ("ambient", "diffuse", "specular", "emission"):
        if per_vertex is not None:
            props[name] = per_vertex[name]
        else:
            props[name] = np.tile(_rgba(getattr(mat, name)), (n, 1))
    cm = (color_material or "").upper().replace("GL_", "")
    if cm:
        targets = {"AMBIENT_AND_DIFFUSE": ("ambient", "diffuse")}.get(cm, (cm.lower(),))
        for t in targets:
            if t in props:
                props[t] = col
    return props


def _light_gl_side(vertices, vs, mat, P, N, V, side="front"):
    L = vs.lighting
    n = vertices.count
    m = _gl_material_arrays(mat, vertices, L.color_material, n, side)
    Ga = _rgba(L.ambient)
    prim = m["emission"][:, :3] + m["ambient"][:, :3] * Ga[None, :3]
    spec = np.zeros((n, 3))
    for lt in L.lights:
        lp = np.asarray(lt.position, np.float64)
        if lp[3] != 0.0:
            D = lp[None, :3] / lp[3] - P
            d = np.sqrt(_dot(D, D))
            VP = D / np.where(d > 0.0, d, 1.0)[:, None]
            k0, k1, k2 = (float(x) for x in lt.attenuation)
            den = k0 + k1 * d + k2 * d * d
            with np.errstate(divide="ignore", invalid="ignore"):
                att = np.where(den > 0.0, 1.0 / np.where(den > 0.0, den, 1.0), 0.0)
        else:
            VP = _normalize(np.tile(lp[:3], (n, 1)))
            att = np.ones(n)      # directional: attenuation 1 (GL 1.5 §2.14.1)
        if float(lt.spot_cutoff) != 180.0:
            sd = np.asarray(lt.spot_direction, np.float64)
            sd = sd / (np.linalg.norm(sd) or 1.0)
            cosv = -(VP @ sd)                               # P_pli V . s_dli
            cc = math.cos(math.radians(float(lt.spot_cutoff)))
            spot = np.where(cosv >= cc, np.maximum(cosv, 0.0) ** float(lt.spot_exponent), 0.0)
            att = att * spot
        ndl = _dot(N, VP)
        prim += att[:, None] * (m["ambient"][:, :3] * np.asarray(lt.ambient, np.float64)[None, :3])
        prim += (att * np.maximum(ndl, 0.0))[:, None] * (
            m["diffuse"][:, :3] * np.asarray(lt.diffuse, np.float64)[None, :3])
        h = _normalize(VP + V)
        ndh = np.maximum(_dot(N, h), 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            p = np.power(ndh, float(mat.shininess))
        # f_i: GL 1.5 §2.14.1 writes "1 if n.VP != 0"; Mesa (light.c) and hardware give
        # no highlight unless the light is in front (n.VP > 0) -- we follow Mesa.
        p = np.where(ndl > 0.0, p, 0.0)
        spec += (att * p)[:, None] * (m["specular"][:, :3] * np.asarray(lt.specular, np.float64)[None, :3])
    primary = np.empty((n, 4))
    secondary = np.zeros((n, 4))
    if L.separate_specular:
        primary[:, :3] = prim
        secondary[:, :3] = spec     # GL 1.2 SEPARATE_SPECULAR_COLOR: into the secondary
    else:
        primary[:, :3] = prim + spec
    primary[:, 3] = m["diffuse"][:, 3]   # alpha = the diffuse material alpha
    return np.clip(primary, 0.0, 1.0), np.clip(secondary, 0.0, 1.0)


def light_gl(vertices, vs):
    """GL 1.x lighting in eye space (GL 1.5 §2.14.1):
    c = e + a*a_cs + sum att*spot*(a*a_l + max(n.VP, 0) d*d_l + f (max(n.h, 0))^s s*s_l).

    Returns (front_primary, front_secondary, back_primary, back_secondary), each (n, 4)
    float64; the back pair is None unless two-sided lighting is on (back faces use the
    back material and -n, §2.14.1)."""
    L = vs.lighting
    n = vertices.count
    mv = np.asarray(vs.modelview, np.float64)
    pe = np.asarray(vertices.position, np.float64) @ mv.T
    wq = np.where(pe[:, 3] != 0.0, pe[:, 3], 1.0)
    P = pe[:, :3] / wq[:, None]
    try:
        nmat = np.linalg.inv(mv[:3, :3]).T     # normals: inverse transpose (§2.11.3)
    except np.linalg.LinAlgError:
        nmat = mv[:3, :3]
    N = _normals(vertices) @ nmat.T
    if L.normalize:
        N = _normalize(N)
    if L.local_viewer:
        V = _normalize(-P)
    else:
        V = np.tile(np.array([0.0, 0.0, 1.0]), (n, 1))
    from .drawcall import GLMaterial
    front = L.material if L.material is not None else GLMaterial()
    fp, fs = _light_gl_side(vertices, vs, front, P, N, V)
    if not L.two_side:
        return fp, fs, None, None
    back = L.back_material if L.back_material is not None else front
    bp, bs = _light_gl_side(vertices, vs, back, P, -N, V, "back")
    return fp, fs, bp, bs


def vertex_colors(vertices, vs):
    """(primary, secondary, back_primary, back_secondary) per vertex, (n, 4) float64; the
    back pair is None unless GL two-sided lighting is on. With lighting off the vertex
    colours pass through."""
    L = vs.lighting
    if L is None or not L.enabled:
        return (np.asarray(vertices.color, np.float64), np.asarray(vertices.specular, np.float64),
                None, None)
    if (L.api or vs.api) == "gl":
        return light_gl(vertices, vs)
    d, s = light_d3d(vertices, vs)
    return d, s, None, None
