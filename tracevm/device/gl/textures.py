"""Texture objects: names, binding, parameters, images and their conversion to texels
(GL 1.5 §3.8), and the per-unit texture a draw samples."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ...spec import gl as spec
from ...interp.values import ArrayValue, Ref, deref, flatten
from ...pipeline.drawcall import TextureUnit
from ...texture.texture import Texture, expand_gl, generate_mipmaps
from .common import (CUBE_FACES, GLError, N, TexObject, _MIN, _PIXFMT, _TARGETS, _WRAP, _invalid_enum,
                     _store_precision)


class TextureState:
    """The texture-object calls."""

    # ------------------------------------------------------------ textures

    def glGenTextures(self, n, out):
        n = self.int_(n, "n")
        if n < 0:
            raise GLError("GL_INVALID_VALUE", "n must not be negative")
        names = []
        for _ in range(n):
            while self.next_texture in self.textures:
                self.next_texture += 1
            names.append(self.next_texture)
            self.textures[self.next_texture] = TexObject(self.next_texture)
            self.next_texture += 1
        if isinstance(out, Ref) and n == 1:
            out.set(names[0])
        elif isinstance(deref(out), ArrayValue):
            arr = deref(out)
            if len(arr) < n:
                raise self.fail(f"the array for {n} texture names holds {len(arr)}")
            for i, nm in enumerate(names):
                arr.set(i, nm)
        elif isinstance(out, Ref):
            out.set(ArrayValue(names))
        else:
            raise self.fail("glGenTextures needs &variable or an array for the names")

    def glDeleteTextures(self, n, names):
        n = self.int_(n, "n")
        v = deref(names)
        vals = [int(x) for x in flatten(v)][:n] if isinstance(v, ArrayValue) else [self.int_(v)]
        for nm in vals:
            if nm in self.textures:
                del self.textures[nm]
                for u in self.units:
                    for t, b in list(u.bindings.items()):
                        if b == nm:
                            u.bindings[t] = 0

    def glIsTexture(self, name):
        return 1 if self.int_(name) in self.textures and self.textures[self.int_(name)].target else 0

    def glBindTexture(self, target, name):
        t = self._enum(target, "texture target", set(_TARGETS))
        nm = self.int_(name, "texture")
        if nm != 0:
            obj = self.textures.get(nm)
            if obj is None:
                # Names glGenTextures never returned bind as GL 1.x allows: create the object.
                obj = self.textures[nm] = TexObject(nm)
            if obj.target is None:
                obj.target = t
            elif obj.target != t:
                raise GLError("GL_INVALID_OPERATION", f"texture {nm} is a {obj.target} texture, not {t}")
        self.units[self.active].bindings[t] = nm

    def _texparam_target(self, target) -> TexObject:
        t = self._enum(target, "texture target", set(_TARGETS))
        return self._texture_for(self.units[self.active], t)

    def _texparam(self, target, pname, values: list):
        obj = self._texparam_target(target)
        name = self._enum(pname, "texture parameter", set(spec.TEXPARAM_BY_NAME))
        sd = spec.TEXPARAM_BY_NAME[name]
        legal = sd.legal
        if name == "GL_TEXTURE_BORDER_COLOR":
            if len(values) < 4:
                raise self.fail("GL_TEXTURE_BORDER_COLOR needs 4 values")
            obj.params[sd.name] = tuple(min(max(float(v), 0.0), 1.0) for v in values[:4])
        elif legal is not None:
            v = int(values[0])
            if v not in legal:
                raise _invalid_enum(f"value for {name}", v)
            obj.params[sd.name] = v
        else:
            v = float(values[0])
            if name in ("GL_TEXTURE_BASE_LEVEL", "GL_TEXTURE_MAX_LEVEL") and v < 0:
                raise GLError("GL_INVALID_VALUE", f"{name} must not be negative")
            obj.params[sd.name] = v
        obj._cache = None

    def glTexParameteri(self, target, pname, param):
        self._texparam(target, pname, [self.num(param)])

    glTexParameterf = glTexParameteri

    def glTexParameteriv(self, target, pname, params):
        self._texparam(target, pname, self.floats(params))

    def glTexParameterfv(self, target, pname, params):
        self._texparam(target, pname, self.floats(params))

    def _pixels_to_rgba(self, pixels, width, height, depth, fmt: str, type_: str, signed_ok: bool):
        """Client pixels -> (4, d, h, w) R, G, B, A floats (GL 1.5 §3.6.4 conversion,
        table 3.15 component assignment); rows bottom to top as given."""
        comps = _PIXFMT[fmt]
        nc = {"RGBA": 4, "BGRA": 4, "RGB": 3, "BGR": 3, "LA": 2, "DUDV": 2}.get(comps, 1)
        p = deref(pixels)
        count = width * height * depth
        if isinstance(p, (int, float)) and p == 0 or p is None:
            raw = np.zeros((count, nc))
            from_image = False
        elif hasattr(p, "rgba"):
            img = p.gl_components(comps) if hasattr(p, "gl_components") else None
            raw = img
            if raw.shape[0] != count:
                raise GLError("GL_INVALID_VALUE", f"the image holds {raw.shape[0]} pixels, the call says {width}x{height}"
                              + (f"x{depth}" if depth > 1 else ""))
            from_image = True
        elif isinstance(p, ArrayValue):
            flat = p.to_numpy(np.float64)
            if len(flat) != count * nc:
                raise GLError("GL_INVALID_VALUE", f"pixels holds {len(flat)} values; {width}x{height}"
                              + (f"x{depth}" if depth > 1 else "") + f" {fmt} needs {count * nc}")
            raw = flat.reshape(count, nc)
            from_image = False
        else:
            raise self.fail("pixels must be a brace list, an array, NULL or tvImage(...)")
        if not from_image:
            if type_ == "GL_UNSIGNED_BYTE":
                raw = raw / 255.0
            elif type_ == "GL_BYTE":
                raw = (2 * raw + 1) / 255.0  # GL 1.5 table 2.9: signed byte -> [-1, 1]
            elif type_ == "GL_UNSIGNED_SHORT":
                raw = raw / 65535.0
            elif type_ == "GL_SHORT":
                raw = (2 * raw + 1) / 65535.0
            elif type_ == "GL_FLOAT":
                raw = raw.astype(np.float64)
        if not signed_ok:
            raw = np.clip(raw, 0.0, 1.0)
        n = count
        r = np.zeros(n)
        g = np.zeros(n)
        b = np.zeros(n)
        a = np.ones(n)
        if comps == "RGBA":
            r, g, b, a = raw.T
        elif comps == "BGRA":
            b, g, r, a = raw.T
        elif comps == "RGB":
            r, g, b = raw.T
        elif comps == "BGR":
            b, g, r = raw.T
        elif comps == "A":
            a = raw[:, 0]
        elif comps == "L":
            r = g = b = raw[:, 0]
        elif comps == "LA":
            r = g = b = raw[:, 0]
            a = raw[:, 1]
        elif comps == "R":
            r = raw[:, 0]
        elif comps == "G":
            g = raw[:, 0]
        elif comps == "B":
            b = raw[:, 0]
        elif comps == "DUDV":
            r, g = raw.T
        rgba = np.stack([r, g, b, a]).reshape(4, depth, height, width)
        return rgba

    def _tex_image(self, target_names, dims, target, level, internalformat, width, height, depth,
                   border, fmt, type_, pixels):
        t = self._enum(target, "texture target", target_names)
        level = self.int_(level, "level")
        ifmt = self.int_(internalformat, "internalformat")
        base = spec.INTERNAL_FORMATS.get(ifmt)
        if base is None:
            raise _invalid_enum("internal format", ifmt)
        fmt_name = self._enum(fmt, "pixel format", set(_PIXFMT))
        type_name = self._enum(type_, "pixel type", {"GL_UNSIGNED_BYTE", "GL_BYTE", "GL_FLOAT",
                                                     "GL_UNSIGNED_SHORT", "GL_SHORT"})
        w, h, d = self.int_(width), self.int_(height), self.int_(depth)
        if self.int_(border) != 0:
            raise GLError("GL_INVALID_VALUE", "texture borders are not supported (border must be 0)")
        limit = self.limits.max_texture3d_size if dims == 3 else self.limits.max_texture_size
        if max(w, h, d) > limit:
            raise self.fail(f"texture size {w}x{h}" + (f"x{d}" if dims == 3 else "") +
                            f" exceeds the limit of {limit} (raise it with "
                            f"{'--max-texture3d-size' if dims == 3 else '--max-texture-size'})")
        if level < 0 or w < 0 or h < 0 or d < 0:
            raise GLError("GL_INVALID_VALUE", "level and sizes must not be negative")
        for s in (w, h, d):
            if s & (s - 1):
                # GL 1.x needs power-of-two sizes (GL 1.5 §3.8.1).
                raise GLError("GL_INVALID_VALUE", f"{s} is not a power of two (GL 1.x textures)")
        if (base == "dudv") != (fmt_name == "GL_DUDV_ATI"):
            raise GLError("GL_INVALID_OPERATION", "GL_DUDV_ATI data goes with a DUDV internal format")
        if t in CUBE_FACES and w != h:
            raise GLError("GL_INVALID_VALUE", "cube-map faces must be square (GL 1.5 §3.8.1)")
        rgba = self._pixels_to_rgba(pixels, w, h, d, fmt_name, type_name, signed_ok=base == "dudv")
        entry = (_store_precision(rgba, base, N(ifmt)), base, N(ifmt) or str(ifmt))
        if t in CUBE_FACES:
            # a face image belongs to the object bound to GL_TEXTURE_CUBE_MAP
            obj = self._texture_for(self.units[self.active], "GL_TEXTURE_CUBE_MAP")
            obj.target = obj.target or "GL_TEXTURE_CUBE_MAP"
            levels = obj.faces.setdefault(CUBE_FACES.index(t), {})
        else:
            obj = self._texture_for(self.units[self.active], t)
            obj.target = obj.target or t
            levels = obj.levels
        levels[level] = entry
        if level == 0 and obj.params.get("GL_GENERATE_MIPMAP"):
            for k in [k for k in levels if k != 0]:
                del levels[k]
        obj._cache = None

    # ------------------------------------------------------------ copies from the framebuffer

    def _framebuffer_rgba(self, x, y, w, h) -> np.ndarray:
        """The colour buffer's window rectangle (x, y from the bottom left) as (4, 1, h, w)
        floats, row 0 the rectangle's bottom row (a texture's t = 0); pixels outside the
        window read 0 (GL 1.5 §3.8.2 leaves them undefined)."""
        img = self.backend.read()                       # (H, W, 4) uint8, top row first
        H, W = img.shape[:2]
        out = np.zeros((4, 1, h, w), np.float32)
        rows = np.arange(y, y + h)                      # window rows, bottom first
        cols = np.arange(x, x + w)
        ok_r = (rows >= 0) & (rows < H)
        ok_c = (cols >= 0) & (cols < W)
        if ok_r.any() and ok_c.any():
            sub = img[(H - 1 - rows[ok_r])[:, None], cols[ok_c][None, :]]   # (hr, wc, 4)
            block = np.moveaxis(sub.astype(np.float32) / np.float32(255.0), -1, 0)
            out[:, 0][np.ix_(range(4), np.flatnonzero(ok_r), np.flatnonzero(ok_c))] = block
        return out

    def glReadPixels(self, x, y, width, height, fmt, type_, pixels):
        """Into an array of at least width * height * components numbers: bytes for
        GL_UNSIGNED_BYTE, [0, 1] floats for GL_FLOAT. GL_LUMINANCE is R + G + B clamped
        (GL 1.5 §4.3.2, the conversion to L); rows bottom first, no row padding (a trace
        array holds one number per component)."""
        f = self._enum(fmt, "pixel format", {"GL_RGBA", "GL_RGB", "GL_BGRA", "GL_BGR", "GL_ALPHA",
                                             "GL_LUMINANCE", "GL_LUMINANCE_ALPHA", "GL_RED",
                                             "GL_GREEN", "GL_BLUE"})
        t = self._enum(type_, "pixel type", {"GL_UNSIGNED_BYTE", "GL_FLOAT"})
        w, h = self.int_(width), self.int_(height)
        if w < 0 or h < 0:
            raise GLError("GL_INVALID_VALUE", "width and height must not be negative")
        rgba = self._framebuffer_rgba(self.int_(x), self.int_(y), w, h)[:, 0]   # (4, h, w)
        r, g, b, a = rgba
        lum = np.minimum(r + g + b, 1.0)
        comps = {"GL_RGBA": (r, g, b, a), "GL_RGB": (r, g, b), "GL_BGRA": (b, g, r, a),
                 "GL_BGR": (b, g, r), "GL_ALPHA": (a,), "GL_LUMINANCE": (lum,),
                 "GL_LUMINANCE_ALPHA": (lum, a), "GL_RED": (r,), "GL_GREEN": (g,),
                 "GL_BLUE": (b,)}[f]
        data = np.stack(comps, axis=-1).reshape(-1)                 # row by row, bottom first
        if t == "GL_UNSIGNED_BYTE":
            vals = [int(v) for v in np.rint(data * 255.0)]
        else:
            vals = [float(v) for v in data]
        arr = deref(pixels)
        if not isinstance(arr, ArrayValue):
            raise self.fail("glReadPixels needs an array to write into")
        if len(arr) < len(vals):
            raise self.fail(f"glReadPixels writes {len(vals)} values; the array holds {len(arr)}")
        for i, v in enumerate(vals):
            arr.set(i, v)

    def glCopyTexImage2D(self, target, level, internalformat, x, y, width, height, border):
        t = self._enum(target, "texture target", {"GL_TEXTURE_2D", *CUBE_FACES})
        level = self.int_(level, "level")
        ifmt = self.int_(internalformat, "internalformat")
        base = spec.INTERNAL_FORMATS.get(ifmt)
        if base is None or base == "dudv":
            raise _invalid_enum("internal format for glCopyTexImage2D", ifmt)
        w, h = self.int_(width), self.int_(height)
        if self.int_(border) != 0:
            raise GLError("GL_INVALID_VALUE", "texture borders are not supported (border must be 0)")
        if level < 0 or w < 0 or h < 0 or (w & (w - 1)) or (h & (h - 1)):
            raise GLError("GL_INVALID_VALUE", "level must not be negative and the sizes powers of two")
        if t in CUBE_FACES and w != h:
            raise GLError("GL_INVALID_VALUE", "cube-map faces must be square (GL 1.5 §3.8.1)")
        rgba = self._framebuffer_rgba(self.int_(x), self.int_(y), w, h)
        entry = (_store_precision(rgba, base, N(ifmt)), base, N(ifmt) or str(ifmt))
        if t in CUBE_FACES:
            obj = self._texture_for(self.units[self.active], "GL_TEXTURE_CUBE_MAP")
            obj.target = obj.target or "GL_TEXTURE_CUBE_MAP"
            obj.faces.setdefault(CUBE_FACES.index(t), {})[level] = entry
        else:
            obj = self._texture_for(self.units[self.active], t)
            obj.target = obj.target or t
            obj.levels[level] = entry
        obj._cache = None

    def _sub_image(self, target, level, x, y, width, height):
        """The 2D level a sub-image call updates, checked (GL 1.5 §3.8.2: a level without
        an image is INVALID_OPERATION, a rectangle outside it INVALID_VALUE):
        ``(texture, level, (rgba, base, format), x, y, w, h)``."""
        t = self._enum(target, "texture target", {"GL_TEXTURE_2D"})
        obj = self._texture_for(self.units[self.active], t)
        level = self.int_(level)
        if level not in obj.levels:
            raise GLError("GL_INVALID_OPERATION", f"level {level} has no image to update")
        entry = obj.levels[level]
        x, y, w, h = self.int_(x), self.int_(y), self.int_(width), self.int_(height)
        if x < 0 or y < 0 or x + w > entry[0].shape[3] or y + h > entry[0].shape[2]:
            raise GLError("GL_INVALID_VALUE", "the sub-image lies outside the texture")
        return obj, level, entry, x, y, w, h

    def glCopyTexSubImage2D(self, target, level, xoffset, yoffset, x, y, width, height):
        obj, level, (rgba, base, fname), xo, yo, w, h = self._sub_image(
            target, level, xoffset, yoffset, width, height)
        sub = self._framebuffer_rgba(self.int_(x), self.int_(y), w, h)
        rgba = rgba.copy()
        rgba[:, :, yo:yo + h, xo:xo + w] = _store_precision(sub, base, fname)
        obj.levels[level] = (rgba, base, fname)
        obj._cache = None

    def glTexImage1D(self, target, level, internalformat, width, border, fmt, type_, pixels):
        self._tex_image({"GL_TEXTURE_1D"}, 1, target, level, internalformat, width, 1, 1,
                        border, fmt, type_, pixels)

    def glTexImage2D(self, target, level, internalformat, width, height, border, fmt, type_, pixels):
        self._tex_image({"GL_TEXTURE_2D", *CUBE_FACES}, 2, target, level, internalformat, width,
                        height, 1, border, fmt, type_, pixels)

    def glTexImage3D(self, target, level, internalformat, width, height, depth, border, fmt, type_, pixels):
        self._tex_image({"GL_TEXTURE_3D"}, 3, target, level, internalformat, width, height, depth,
                        border, fmt, type_, pixels)

    def glTexSubImage2D(self, target, level, x, y, width, height, fmt, type_, pixels):
        obj, level, (rgba, base, fname), x, y, w, h = self._sub_image(target, level, x, y,
                                                                      width, height)
        sub = self._pixels_to_rgba(pixels, w, h, 1, self._enum(fmt, "pixel format", set(_PIXFMT)),
                                   self._enum(type_, "pixel type", {"GL_UNSIGNED_BYTE", "GL_BYTE", "GL_FLOAT"}),
                                   signed_ok=base == "dudv")
        rgba = rgba.copy()
        rgba[:, :, y:y + h, x:x + w] = sub
        obj.levels[level] = (rgba, base, fname)
        obj._cache = None

    def _param(self, obj: TexObject, name: str):
        if name in obj.params:
            return obj.params[name]
        return spec.TEXPARAM_BY_NAME[name].default

    def _chain(self, obj: TexObject, levels: dict):
        """The mip chain of one image set (a 2D/3D object, or one cube face): a list of
        (4, d, h, w) arrays, or None when the filter needs mipmaps the set lacks (GL 1.5
        §3.8.10 completeness)."""
        rgba0, base, fname = levels[0]
        minf = N(self._param(obj, "GL_TEXTURE_MIN_FILTER"))
        mipmapped = _MIN.get(minf, ("linear", "none"))[1] != "none"
        if obj.params.get("GL_GENERATE_MIPMAP") and len(levels) == 1:
            return generate_mipmaps(rgba0)
        chain = [rgba0]
        c = rgba0
        while max(c.shape[1:]) > 1:
            nxt = levels.get(len(chain))
            want = tuple(max(s // 2, 1) for s in c.shape[1:])
            if nxt is None or nxt[0].shape[1:] != want or nxt[1] != base:
                break
            chain.append(nxt[0])
            c = nxt[0]
        if mipmapped and max(c.shape[1:]) != 1:
            return None
        return chain

    def _resolve_texture(self, obj: TexObject) -> Optional[Texture]:
        """The Texture of a complete object, or None (GL 1.5 §3.8.10 completeness; a cube
        map is "cube complete" when its six level-0 faces share one size and format)."""
        if obj._cache is not None:
            return obj._cache[0]
        tex = None
        if obj.target == "GL_TEXTURE_CUBE_MAP":
            tex = self._resolve_cube(obj)
        elif 0 in obj.levels:
            chain = self._chain(obj, obj.levels)
            if chain is not None:
                _, base, fname = obj.levels[0]
                levels = [expand_gl(base, lv) for lv in chain]
                tex = Texture(levels=levels, base_format=base,
                              target={"GL_TEXTURE_3D": "3d", "GL_TEXTURE_1D": "1d"}.get(obj.target, "2d"),
                              format=fname, name=f"GL texture {obj.name}")
        obj._cache = (tex,)
        return tex

    def _resolve_cube(self, obj: TexObject) -> Optional[Texture]:
        if sorted(obj.faces) != list(range(6)) or any(0 not in f for f in obj.faces.values()):
            return None
        first = obj.faces[0][0]
        if any(f[0][0].shape != first[0].shape or f[0][1] != first[1] for f in obj.faces.values()):
            return None
        faces = []
        for k in range(6):
            chain = self._chain(obj, obj.faces[k])
            if chain is None:
                return None
            faces.append(Texture(levels=[expand_gl(first[1], lv) for lv in chain],
                                 base_format=first[1], target="2d", format=first[2],
                                 name=f"GL texture {obj.name} {CUBE_FACES[k][23:]}"))
        n = min(len(f.levels) for f in faces)
        for f in faces:
            f.levels = f.levels[:n]
        return Texture(levels=faces[0].levels, base_format=first[1], target="cube",
                       format=first[2], name=f"GL texture {obj.name}", faces=faces)

    # ------------------------------------------------------------ the texture of a unit at a draw

    def _unit_state(self, i: int):
        u = self.units[i]
        # Priority among enabled targets: cube map > 3D > 2D > 1D (GL 1.5 §3.8.15).
        for t in ("GL_TEXTURE_CUBE_MAP", "GL_TEXTURE_3D", "GL_TEXTURE_2D", "GL_TEXTURE_1D"):
            if t in u.enables:
                obj = self._texture_for(u, t)
                return t, obj, self._resolve_texture(obj)
        return None, None, None

    def _texture_unit(self, i: int, obj: TexObject, tex: Texture) -> TextureUnit:
        u = self.units[i]
        minf, mipf = _MIN.get(N(self._param(obj, "GL_TEXTURE_MIN_FILTER")), ("linear", "none"))
        magf = "nearest" if N(self._param(obj, "GL_TEXTURE_MAG_FILTER")) == "GL_NEAREST" else "linear"
        wrap = tuple(_WRAP.get(N(self._param(obj, p)), "wrap")
                     for p in ("GL_TEXTURE_WRAP_S", "GL_TEXTURE_WRAP_T", "GL_TEXTURE_WRAP_R"))
        return TextureUnit(texture=tex, target=tex.target, coord_set=i, min_filter=minf,
                           mag_filter=magf, mip_filter=mipf, address=wrap,
                           border_color=tuple(self._param(obj, "GL_TEXTURE_BORDER_COLOR")),
                           lod_bias=u.lod_bias + float(self._param(obj, "GL_TEXTURE_LOD_BIAS")),
                           base_level=int(self._param(obj, "GL_TEXTURE_BASE_LEVEL")),
                           max_level=int(self._param(obj, "GL_TEXTURE_MAX_LEVEL")))
