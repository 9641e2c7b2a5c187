"""Cross-compiling the native FMU's C sources for every FMI 2.0 platform (standard library only).

The compiler is ``zig cc`` from the ``ziglang`` wheel (``pip install rocketfmu[native]``): one
download builds for Linux, Windows and macOS from any of them.  Without it, Linux falls back to the
system ``cc``/``gcc`` and Windows to ``x86_64-w64-mingw32-gcc``; macOS needs zig.

Platforms (FMI 2.0 binary folder names, section 2.4 of the standard):

* ``linux64``: x86_64 ELF against glibc 2.17 (zig links against that version's symbols, so the
  library loads on hosts as old as CentOS 7), libm linked.
* ``win64``: x86_64 PE DLL, no ``lib`` prefix; the C runtime and compiler support are linked in
  statically, so it imports only Windows' own DLLs (KERNEL32 and the C runtime Windows ships).
* ``darwin64``: FMI 2.0 has this one folder for macOS.  An FMI 2.0 host on Apple Silicon loads
  ``binaries/darwin64/<id>.dylib`` into an arm64 process (fmpy names its platform ``darwin64`` on
  both architectures), and an arm64 process cannot load an x86_64-only library.  So ``darwin64``
  holds a universal (fat) Mach-O with an x86_64 and an arm64 slice; the fat header is written here
  (no Apple ``lipo`` needed), and each slice is ad-hoc signed by zig's linker.

Compiled libraries are cached: the key is the SHA-256 of the sources, the headers they can see,
the defines, the target, the flags and the compiler's version; the cache folder is
``$ROCKETFMU_NATIVE_CACHE``, else ``$XDG_CACHE_HOME/rocketfmu/native``, else
``~/.cache/rocketfmu/native``.  Zig's first build for a target also compiles that target's C
library once (about a minute), in zig's own cache.

``exported_symbols`` reads the dynamic symbol table of an ELF, PE or Mach-O file itself, so the
macOS and Windows binaries can be checked on a Linux machine that cannot run them.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import shutil
import struct
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from rocketfmu.core.errors import ConfigError


@dataclass(frozen=True)
class Platform:
    """One FMI 2.0 binary folder: the zig target(s) whose binaries it holds, the file suffixes."""

    name: str
    zig_targets: tuple[str, ...]
    shared_ext: str
    exe_ext: str


PLATFORMS: dict[str, Platform] = {
    "linux64": Platform("linux64", ("x86_64-linux-gnu.2.17",), ".so", ""),
    "win64": Platform("win64", ("x86_64-windows-gnu",), ".dll", ".exe"),
    # macOS 11 is the first release that runs on Apple Silicon; both slices target it.
    "darwin64": Platform("darwin64", ("x86_64-macos.11.0", "aarch64-macos.11.0"), ".dylib", ""),
}

# Every zig target a platform is built from -> its platform.
_TARGET_PLATFORM = {t: p for p in PLATFORMS.values() for t in p.zig_targets}

# Common flags.  -ffp-contract=off: no fused multiply-add, so the same source gives the same
# floating-point results on every platform and compiler.  -fvisibility=hidden: only what the
# source marks for export (the FMI headers' FMI2_Export) is visible.
CFLAGS = ["-std=c99", "-O2", "-ffp-contract=off", "-fvisibility=hidden", "-Wall", "-Wextra"]

# Bump when the way a library is built changes, so old cache entries are not reused.
_CACHE_FORMAT = "1"


def _platform(target: str) -> Platform:
    if target in PLATFORMS:
        return PLATFORMS[target]
    if target in _TARGET_PLATFORM:
        return _TARGET_PLATFORM[target]
    allowed = ", ".join(list(PLATFORMS) + list(_TARGET_PLATFORM))
    raise ConfigError(f"target {target!r} is not a platform we build; allowed: {allowed}")


def have_zig() -> bool:
    """Whether the ``ziglang`` package is importable in this interpreter."""
    return importlib.util.find_spec("ziglang") is not None


def _zig_triple(target: str) -> str:
    """The single zig target of ``target`` (a platform with one slice, or a zig target)."""
    if target in _TARGET_PLATFORM:
        return target
    plat = _platform(target)
    if len(plat.zig_targets) != 1:
        raise ConfigError(
            f"target {target!r} is built from several slices; ask for one of {', '.join(plat.zig_targets)}"
        )
    return plat.zig_targets[0]


def compiler(target: str) -> list[str]:
    """The C compiler's command prefix for ``target`` (a platform name or one of its zig targets).

    Zig when the ``ziglang`` package is importable; else the system ``cc``/``gcc`` for linux64 and
    ``x86_64-w64-mingw32-gcc`` for win64 when on PATH.  ConfigError when none is available.
    """
    plat = _platform(target)
    if have_zig():
        return [sys.executable, "-m", "ziglang", "cc", "-target", _zig_triple(target)]
    fallback = {"linux64": ["cc", "gcc"], "win64": ["x86_64-w64-mingw32-gcc"]}.get(plat.name, [])
    for exe in fallback:
        found = shutil.which(exe)
        if found:
            return [found]
    wanted = "zig (the ziglang package)" + "".join(f" or {e}" for e in fallback)
    raise ConfigError(
        f"platform {plat.name}: no C compiler found, needs {wanted}; "
        "install it with `pip install ziglang` (or `pip install rocketfmu[native]`)"
    )


def is_zig(cmd: list[str]) -> bool:
    return len(cmd) >= 4 and cmd[1:4] == ["-m", "ziglang", "cc"]


@functools.lru_cache(maxsize=None)
def _version_of(cmd0: tuple[str, ...]) -> str:
    """The compiler's version line(s), part of the cache key."""
    probe = [*cmd0[:3], "version"] if is_zig(list(cmd0)) else [cmd0[0], "--version"]
    try:
        r = subprocess.run(probe, capture_output=True, text=True, timeout=120)
    except OSError as e:
        raise ConfigError(f"compiler {cmd0[0]!r} does not start: {e}") from None
    return (r.stdout or r.stderr).strip().splitlines()[0] if (r.stdout or r.stderr).strip() else "unknown"


def compiler_version(target: str) -> str:
    """The version of the compiler ``compiler(target)`` runs (zig's version, or gcc's first line)."""
    cmd = compiler(target)
    return ("zig " if is_zig(cmd) else "") + _version_of(tuple(cmd[:4] if is_zig(cmd) else cmd[:1]))


def cache_dir() -> Path:
    """Where compiled libraries are kept (see the module docstring)."""
    env = os.environ.get("ROCKETFMU_NATIVE_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rocketfmu" / "native"


def _flags(cmd: list[str], triple: str, kind: str) -> list[str]:
    """Platform flags after the common ones; kind: 'shared' or 'exe'."""
    plat = _TARGET_PLATFORM[triple]
    zig = is_zig(cmd)
    flags = []
    if kind == "shared":
        flags.append("-shared")
    if plat.name == "linux64":
        if kind == "shared":
            # -z defs: an undefined symbol is a link error now, not a load error on the host.
            flags += ["-fPIC", "-Wl,-z,defs"]
        flags += ["-lm"]
        if not zig:
            flags += ["-static-libgcc"]
    elif plat.name == "win64":
        if not zig:
            # mingw-gcc: libgcc and winpthread linked in, so the DLL needs no MinGW runtime DLL.
            flags += ["-static-libgcc", "-static"]
    elif plat.name == "darwin64":
        if kind == "shared":
            name = "@rpath/lib"  # replaced below by the caller's file name
            flags += [f"-Wl,-install_name,{name}"]
    return flags


def _hash_inputs(sources, include_dirs, defines, triple, cmd, kind, extra) -> str:
    """The cache key: every byte the compiler can read, how it is asked to read it, its version."""
    h = hashlib.sha256()

    def add(label: str, data: bytes) -> None:
        h.update(label.encode() + b"\0" + len(data).to_bytes(8, "little") + data)

    add("format", _CACHE_FORMAT.encode())
    add("kind", kind.encode())
    add("triple", triple.encode())
    add("version", compiler_version(triple).encode())
    add("cmd", " ".join(Path(c).name for c in cmd[:1]).encode())
    add("flags", " ".join(CFLAGS + extra).encode())
    for k in sorted(defines):
        add("define", f"{k}={defines[k]}".encode())
    for src in sources:
        add("source:" + Path(src).name, Path(src).read_bytes())
    # The headers the sources can see: every .h in the include folders and beside the sources.
    # Hashing a header that is not included only costs a rebuild when it changes.
    seen = set()
    folders = [Path(d) for d in include_dirs] + [Path(s).parent for s in sources]
    for i, folder in enumerate(folders):
        for hdr in sorted(folder.glob("*.h")):
            key = hdr.resolve()
            if key in seen:
                continue
            seen.add(key)
            add(f"header:{i}:{hdr.name}", hdr.read_bytes())
    return h.hexdigest()


def _check_inputs(sources, include_dirs) -> None:
    problems = []
    if not sources:
        problems.append("sources: empty; give at least one .c file")
    for s in sources:
        if not Path(s).is_file():
            problems.append(f"source {s}: no such file")
    for d in include_dirs:
        if not Path(d).is_dir():
            problems.append(f"include dir {d}: no such folder")
    if problems:
        raise ConfigError(problems)


def _first_errors(stderr: str, limit: int = 12) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    errs = [i for i, ln in enumerate(lines) if "error" in ln.lower()]
    start = max(0, errs[0] - 1) if errs else 0
    return "\n".join(lines[start:start + limit])


def _run_compiler(argv: list[str], what: str, cwd: Path) -> str:
    try:
        r = subprocess.run(argv, capture_output=True, text=True, cwd=cwd, timeout=900)
    except OSError as e:
        raise ConfigError(f"{what}: the compiler {argv[0]!r} does not start: {e}") from None
    except subprocess.TimeoutExpired:
        raise ConfigError(f"{what}: the compiler took more than 900 s") from None
    if r.returncode != 0:
        raise ConfigError(f"{what} failed (exit {r.returncode}):\n{_first_errors(r.stderr)}")
    return r.stderr


def _build_one(sources, include_dirs, defines, triple, out_name, kind, workdir: Path, libs) -> tuple[Path, str]:
    """Compile and link one slice into workdir; returns (file, compiler warnings)."""
    cmd = compiler(triple)
    if not is_zig(cmd) and _TARGET_PLATFORM[triple].name == "darwin64":
        raise ConfigError(f"target {triple}: only zig builds macOS binaries; `pip install ziglang`")
    extra = _flags(cmd, triple, kind) + [f"-l{lib}" for lib in libs]
    extra = [f.replace("@rpath/lib", f"@rpath/{out_name}") for f in extra]
    argv = list(cmd) + CFLAGS
    argv += [f"-I{Path(d).resolve()}" for d in include_dirs]
    argv += [f"-D{k}" if v is None else f"-D{k}={v}" for k, v in sorted(defines.items())]
    argv += [str(Path(s).resolve()) for s in sources]
    argv += ["-o", str(workdir / out_name)] + extra
    what = f"{triple}: compiling {', '.join(Path(s).name for s in sources)}"
    warn = _run_compiler(argv, what, workdir)
    return workdir / out_name, warn


def _atomic_copy(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{dst.name}.", dir=dst.parent)
    os.close(fd)
    try:
        shutil.copyfile(src, tmp)
        os.chmod(tmp, 0o755)
        os.replace(tmp, dst)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _build(sources, include_dirs, defines, target, out: Path, kind: str, cache: bool, libs=()) -> Path:
    sources = [Path(s) for s in sources]
    include_dirs = [Path(d) for d in include_dirs]
    defines = dict(defines or {})
    plat = _platform(target)
    triples = (target,) if target in _TARGET_PLATFORM else plat.zig_targets
    _check_inputs(sources, include_dirs)
    out = Path(out)
    ext = plat.shared_ext if kind == "shared" else plat.exe_ext
    if out.suffix != ext and not (ext == "" and out.suffix == ""):
        raise ConfigError(f"out {out}: a {plat.name} {'library' if kind == 'shared' else 'program'} ends in {ext!r}")
    keys = []
    for t in triples:
        cmd = compiler(t)
        flags = _flags(cmd, t, kind) + [f"-l{lib}" for lib in libs]
        keys.append(_hash_inputs(sources, include_dirs, defines, t, cmd, kind + ":" + out.name, flags))
    key = hashlib.sha256(("+".join(keys)).encode()).hexdigest()
    cached = cache_dir() / key[:2] / f"{key}{ext}"
    if cache and cached.is_file():
        _atomic_copy(cached, out)
        return out
    with tempfile.TemporaryDirectory(prefix="rocketfmu-cc-") as tmp:
        tmpd = Path(tmp)
        slices = []
        for i, t in enumerate(triples):
            d = tmpd / str(i)
            d.mkdir()
            f, warn = _build_one(sources, include_dirs, defines, t, out.name, kind, d, libs)
            if warn.strip():
                sys.stderr.write(warn if warn.endswith("\n") else warn + "\n")
            slices.append(f)
        built = slices[0] if len(slices) == 1 else write_fat_macho(slices, tmpd / out.name)
        if cache:
            _atomic_copy(built, cached)
        _atomic_copy(built, out)
    return out


def compile_shared(sources: list[Path], include_dirs: list[Path], defines: dict, target: str, out: Path,
                   *, cache: bool = True, libs: tuple[str, ...] = ()) -> Path:
    """Build a shared library for ``target`` (a platform name, or one zig target) at ``out``.

    out must end in the platform's suffix (.so, .dll, .dylib); the sources must mark their exports
    (FMI2_Export).  defines: name -> value (None: defined without a value).  Returns out.
    libs: extra libraries to link (names for -l).  ConfigError with the compiler's first error
    lines when it fails.
    """
    return _build(sources, include_dirs, defines, target, out, "shared", cache, libs)


def compile_executable(sources: list[Path], include_dirs: list[Path], defines: dict, target: str, out: Path,
                       *, cache: bool = True, libs: tuple[str, ...] = ()) -> Path:
    """Build a program for ``target`` at ``out`` (``.exe`` on win64, no suffix elsewhere); as compile_shared."""
    return _build(sources, include_dirs, defines, target, out, "exe", cache, libs)


# ---------------------------------------------------------------------------------------------
# Mach-O universal binaries

_CPU_TYPES = {0x01000007: "x86_64", 0x0100000C: "arm64"}
_FAT_MAGIC = 0xCAFEBABE
_MH_MAGIC_64 = 0xFEEDFACF


def write_fat_macho(slices: list[Path], out: Path) -> Path:
    """Join thin 64-bit Mach-O files into one universal file (what Apple's ``lipo -create`` writes).

    Header: big-endian magic, slice count, then per slice (cputype, cpusubtype, offset, size,
    log2 alignment); each slice starts on a 16 KiB boundary (arm64's page size, a multiple of
    x86_64's 4 KiB).
    """
    align = 14
    datas = [Path(s).read_bytes() for s in slices]
    arches = []
    for s, d in zip(slices, datas):
        magic, cputype, cpusub = struct.unpack_from("<III", d, 0)
        if magic != _MH_MAGIC_64:
            raise ConfigError(f"slice {s}: not a thin 64-bit Mach-O file")
        arches.append((cputype, cpusub))
    if len({a[0] for a in arches}) != len(arches):
        raise ConfigError("slices: two slices of the same CPU type")
    header = struct.pack(">II", _FAT_MAGIC, len(datas))
    offset = 1 << align
    entries, body = [], b""
    for (cputype, cpusub), d in zip(arches, datas):
        entries.append(struct.pack(">IIIII", cputype, cpusub, offset, len(d), align))
        pad = (-len(d)) % (1 << align)
        body += d + b"\0" * pad
        offset += len(d) + pad
    head = header + b"".join(entries)
    blob = head + b"\0" * ((1 << align) - len(head)) + body
    Path(out).write_bytes(blob)
    return Path(out)


def macho_slices(data: bytes) -> dict[str, bytes]:
    """The thin Mach-O images of a file's bytes by architecture name (one for a thin file)."""
    (magic,) = struct.unpack_from(">I", data, 0)
    if magic == _FAT_MAGIC:
        (n,) = struct.unpack_from(">I", data, 4)
        out = {}
        for i in range(n):
            cputype, _sub, off, size, _al = struct.unpack_from(">IIIII", data, 8 + 20 * i)
            out[_CPU_TYPES.get(cputype, hex(cputype))] = data[off:off + size]
        return out
    (lmagic, cputype) = struct.unpack_from("<II", data, 0)
    if lmagic != _MH_MAGIC_64:
        raise ValueError("not a 64-bit Mach-O file")
    return {_CPU_TYPES.get(cputype, hex(cputype)): data}


def _uleb(data: bytes, pos: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        b = data[pos]
        pos += 1
        value |= (b & 0x7F) << shift
        shift += 7
        if b < 0x80:
            return value, pos


def _macho_exports(d: bytes) -> set[str]:
    """Exported names of one thin Mach-O image: its export trie (what dyld's dlsym reads), else
    the external defined symbols of LC_SYMTAB.  Names without the C leading underscore."""
    ncmds, sizeofcmds = struct.unpack_from("<II", d, 16)
    pos = 32
    trie = symtab = None
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", d, pos)
        if cmd in (0x22, 0x80000022):  # LC_DYLD_INFO(_ONLY): export_off, export_size at +40
            off, sz = struct.unpack_from("<II", d, pos + 40)
            if sz:
                trie = (off, sz)
        elif cmd == 0x80000033:  # LC_DYLD_EXPORTS_TRIE: dataoff, datasize
            trie = struct.unpack_from("<II", d, pos + 8)
        elif cmd == 0x2:  # LC_SYMTAB
            symtab = struct.unpack_from("<IIII", d, pos + 8)
        pos += size
    names = set()
    if trie:
        off, sz = trie
        t = d[off:off + sz]
        stack = [(0, b"")]
        visited = set()
        while stack:
            node, prefix = stack.pop()
            if node in visited or node >= len(t):
                continue
            visited.add(node)
            term, p = _uleb(t, node)
            if term:
                names.add(prefix.decode())
            p += term
            nchild = t[p]
            p += 1
            for _ in range(nchild):
                end = t.index(b"\0", p)
                label = t[p:end]
                child, p = _uleb(t, end + 1)
                stack.append((child, prefix + label))
    elif symtab:
        symoff, nsyms, stroff, _strsize = symtab
        for i in range(nsyms):
            strx, ntype, _sect, _desc, _val = struct.unpack_from("<IBBHQ", d, symoff + 16 * i)
            # N_EXT set, N_PEXT clear, not a debug (stab) entry, defined in a section (N_SECT).
            if ntype & 0xE0 or not ntype & 0x01 or ntype & 0x10 or (ntype & 0x0E) != 0x0E:
                continue
            end = d.index(b"\0", stroff + strx)
            names.add(d[stroff + strx:end].decode())
    return {n[1:] if n.startswith("_") else n for n in names}


# ---------------------------------------------------------------------------------------------
# ELF and PE


def _elf_sections(d: bytes):
    if d[4] != 2 or d[5] != 1:
        raise ValueError("only little-endian 64-bit ELF is read")
    shoff, = struct.unpack_from("<Q", d, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", d, 0x3A)
    secs = []
    for i in range(shnum):
        (_name, stype, _flags, _addr, off, size, link, _info, _align, entsize) = struct.unpack_from(
            "<IIQQQQIIQQ", d, shoff + i * shentsize)
        secs.append((stype, off, size, link, entsize))
    return secs


def _cstr(d: bytes, pos: int) -> str:
    return d[pos:d.index(b"\0", pos)].decode()


def _elf_exports(d: bytes) -> set[str]:
    secs = _elf_sections(d)
    names = set()
    for stype, off, size, link, _ent in secs:
        if stype != 11:  # SHT_DYNSYM
            continue
        stroff = secs[link][1]
        for p in range(off + 24, off + size, 24):  # entry 0 is the null symbol
            name, info, other, shndx = struct.unpack_from("<IBBH", d, p)
            bind, vis = info >> 4, other & 3
            if shndx != 0 and bind in (1, 2) and vis in (0, 3):  # defined, global/weak, default/protected
                names.add(_cstr(d, stroff + name))
    return names


def _pe_layout(d: bytes):
    (e_lfanew,) = struct.unpack_from("<I", d, 0x3C)
    if d[e_lfanew:e_lfanew + 4] != b"PE\0\0":
        raise ValueError("no PE signature")
    coff = e_lfanew + 4
    _machine, nsec = struct.unpack_from("<HH", d, coff)
    (opt_size,) = struct.unpack_from("<H", d, coff + 16)
    opt = coff + 20
    (magic,) = struct.unpack_from("<H", d, opt)
    dirs = opt + (112 if magic == 0x20B else 96)
    sections = []
    for i in range(nsec):
        vsize, vaddr, rawsize, rawptr = struct.unpack_from("<IIII", d, opt + opt_size + 40 * i + 8)
        sections.append((vaddr, max(vsize, rawsize), rawptr))

    def rva(r: int) -> int:
        for vaddr, size, raw in sections:
            if vaddr <= r < vaddr + size:
                return r - vaddr + raw
        raise ValueError(f"RVA {r:#x} in no section")

    def directory(i: int) -> tuple[int, int]:
        return struct.unpack_from("<II", d, dirs + 8 * i)

    return rva, directory


def _pe_exports(d: bytes) -> set[str]:
    rva, directory = _pe_layout(d)
    exp_rva, exp_size = directory(0)
    if not exp_size:
        return set()
    e = rva(exp_rva)
    nnames, _funcs, names_rva = struct.unpack_from("<III", d, e + 24)
    names_at = rva(names_rva)
    return {_cstr(d, rva(struct.unpack_from("<I", d, names_at + 4 * i)[0])) for i in range(nnames)}


def _kind(d: bytes) -> str:
    if d[:4] == b"\x7fELF":
        return "elf"
    if d[:2] == b"MZ":
        return "pe"
    if d[:4] in (b"\xca\xfe\xba\xbe", b"\xcf\xfa\xed\xfe"):
        return "macho"
    return "unknown"


_KIND_OF = {"linux64": "elf", "win64": "pe", "darwin64": "macho"}


def _read_binary(path: Path, target: str) -> tuple[bytes, str]:
    plat = _platform(target)
    d = Path(path).read_bytes()
    kind = _kind(d)
    if kind != _KIND_OF[plat.name]:
        raise ConfigError(f"library {path}: a {kind} file, but {plat.name} needs {_KIND_OF[plat.name]}")
    return d, kind


def exported_symbols(path: Path, target: str) -> set[str]:
    """The names a host can look up in a built library (dlsym / GetProcAddress).

    ELF: the defined global symbols of .dynsym; PE: the export directory's names; Mach-O: the
    export trie without the leading underscore; for a universal file, the names every slice
    exports (see ``exported_symbols_by_arch`` for each).  ConfigError when the file is not of the
    target's format.
    """
    d, kind = _read_binary(path, target)
    if kind == "elf":
        return _elf_exports(d)
    if kind == "pe":
        return _pe_exports(d)
    per = [_macho_exports(s) for s in macho_slices(d).values()]
    return set.intersection(*per) if per else set()


def exported_symbols_by_arch(path: Path) -> dict[str, set[str]]:
    """Exported names of each slice of a Mach-O file by architecture (x86_64, arm64)."""
    return {a: _macho_exports(s) for a, s in macho_slices(Path(path).read_bytes()).items()}


def dependencies(path: Path, target: str) -> list[str]:
    """The shared libraries a built binary needs at load time: ELF DT_NEEDED, the PE import
    directory's DLL names, Mach-O LC_LOAD_DYLIB paths (every slice)."""
    d, kind = _read_binary(path, target)
    out: list[str] = []
    if kind == "elf":
        secs = _elf_sections(d)
        for stype, off, size, link, _ent in secs:
            if stype != 6:  # SHT_DYNAMIC
                continue
            stroff = secs[link][1]
            for p in range(off, off + size, 16):
                tag, val = struct.unpack_from("<qQ", d, p)
                if tag == 0:
                    break
                if tag == 1:  # DT_NEEDED
                    out.append(_cstr(d, stroff + val))
        return out
    if kind == "pe":
        rva, directory = _pe_layout(d)
        imp_rva, imp_size = directory(1)
        if imp_size:
            p = rva(imp_rva)
            while True:
                name_rva = struct.unpack_from("<I", d, p + 12)[0]
                if name_rva == 0:
                    break
                out.append(_cstr(d, rva(name_rva)))
                p += 20
        return out
    for s in macho_slices(d).values():
        ncmds, _ = struct.unpack_from("<II", s, 16)
        pos = 32
        for _ in range(ncmds):
            cmd, size = struct.unpack_from("<II", s, pos)
            if cmd in (0xC, 0x18 | 0x80000000, 0x1F | 0x80000000):  # LC_LOAD_DYLIB, WEAK, REEXPORT
                (name_off,) = struct.unpack_from("<I", s, pos + 8)
                name = _cstr(s, pos + name_off)
                if name not in out:
                    out.append(name)
            pos += size
    return out


def glibc_versions(path: Path) -> set[str]:
    """The GLIBC_x.y symbol versions an ELF library needs (its .gnu.version_r)."""
    d, _ = _read_binary(path, "linux64")
    secs = _elf_sections(d)
    found = set()
    for stype, off, _size, link, _ent in secs:
        if stype != 0x6FFFFFFE:  # SHT_GNU_verneed
            continue
        stroff = secs[link][1]
        p = off
        while True:
            _ver, cnt, _file, aux, nxt = struct.unpack_from("<HHIII", d, p)
            a = p + aux
            for _ in range(cnt):
                _hash, _flags, _other, name, anext = struct.unpack_from("<IHHII", d, a)
                found.add(_cstr(d, stroff + name))
                a += anext
            if not nxt:
                break
            p += nxt
    return found


def macho_has_signature(path: Path) -> dict[str, bool]:
    """Whether each slice carries LC_CODE_SIGNATURE (macOS on arm64 refuses unsigned code)."""
    out = {}
    for arch, s in macho_slices(Path(path).read_bytes()).items():
        ncmds, _ = struct.unpack_from("<II", s, 16)
        pos, signed = 32, False
        for _ in range(ncmds):
            cmd, size = struct.unpack_from("<II", s, pos)
            signed |= cmd == 0x1D
            pos += size
        out[arch] = signed
    return out
