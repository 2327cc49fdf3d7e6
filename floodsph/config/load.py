"""Loading case files: built-in lookup, TOML parsing, --set overrides, validation, TOML export."""

from __future__ import annotations

import codecs
import inspect
import json
import os
import re
import stat
import tomllib
from collections.abc import Iterable
from importlib import resources
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

from pydantic import BaseModel, ValidationError

from floodsph.config.errors import CaseConfigError, format_path
from floodsph.config.schema import CaseConfig

_KINDS = {"float": "a number", "int": "an integer", "bool": "true or false", "string": "a string",
          "list": "a list", "dict": "a table", "model": "a table", "tuple": "a list"}


def builtin_cases() -> dict[str, tuple[Path, str]]:
    """Built-in cases: name (file stem) → (path of the shipped TOML, one-line description)."""
    out = {}
    for entry in sorted(resources.files("floodsph").joinpath("cases").iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            try:
                desc = tomllib.loads(entry.read_text(encoding="utf-8")).get("case", {}).get("description", "")
            except tomllib.TOMLDecodeError:
                desc = "(unreadable case file)"
            out[entry.name[: -len(".toml")]] = (Path(str(entry)), str(desc))
    return out


def resolve_case_source(source: str | Path) -> Path:
    """A TOML path if that file exists, else the path of the built-in case of that name."""
    path = Path(source)
    if path.exists():  # a file, or a directory / special file that read_case_toml reports
        return path
    cases = builtin_cases()
    if str(source) in cases:
        return cases[str(source)][0]
    raise CaseConfigError(f"{str(source)!r} is neither an existing case file nor a built-in case "
                          f"(built-in: {', '.join(cases) or 'none'})")


def read_case_toml(path: Path) -> dict[str, Any]:
    """Parse a UTF-8 TOML file (a leading byte-order mark is allowed); a syntax error, a byte that is
    not UTF-8, an unreadable path or one that is not a regular file (a FIFO would block the read) becomes a
    CaseConfigError naming the file (and line, column)."""
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise CaseConfigError([("", f"cannot read the file: {exc.strerror or exc}")], source=str(path)) from None
    if stat.S_ISDIR(mode):
        raise CaseConfigError([("", "is a directory, not a case file")], source=str(path))
    if not stat.S_ISREG(mode):  # a FIFO, socket or device: reading it could block forever
        raise CaseConfigError([("", "is not a regular file (a pipe, socket or device); give the path of a "
                                "TOML case file")], source=str(path))
    try:
        raw = Path(path).read_bytes()
    except IsADirectoryError:
        raise CaseConfigError([("", "is a directory, not a case file")], source=str(path)) from None
    except OSError as exc:
        raise CaseConfigError([("", f"cannot read the file: {exc.strerror or exc}")], source=str(path)) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        start = exc.start + (len(codecs.BOM_UTF8) if raw.startswith(codecs.BOM_UTF8) else 0)
        line = raw.count(b"\n", 0, start) + 1
        column = len(raw[raw.rfind(b"\n", 0, start) + 1: start].decode("utf-8-sig")) + 1  # in characters
        raise CaseConfigError([("", f"line {line}, column {column}: byte 0x{raw[start]:02x} is not UTF-8 "
                                "text; save the case file as UTF-8")], source=str(path)) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(exc))
        where = f"line {m.group(1)}, column {m.group(2)}: " if m else ""
        msg = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(exc))
        raise CaseConfigError([("", f"{where}TOML syntax error: {msg}")], source=str(path)) from None


def _parse_value(text: str, override: str) -> Any:
    """An override value as one TOML value (0.02, "x", [1, 0], true), else the bare string."""
    try:
        parsed = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        return text.strip()
    except RecursionError:
        raise CaseConfigError([(f"--set {override}", "the value nests too deeply")]) from None
    if set(parsed) != {"v"}:
        raise CaseConfigError([(f"--set {override}", "the value must be a single TOML value")])
    return parsed["v"]


def apply_override(data: dict[str, Any], override: str) -> None:
    """Apply one ``"section.key=value"`` override in place; list entries are addressed by index."""
    key, sep, text = override.partition("=")
    parts = [p.strip() for p in key.strip().split(".")]
    if not sep or not all(parts):
        raise CaseConfigError([(f"--set {override}", "an override must have the form section.key=value "
                                "(no empty key parts)")])
    node: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(parts[: depth + 1])
        if isinstance(node, list):
            if not (part.isascii() and part.isdigit()) or int(part) >= len(node):
                n = len(node)
                raise CaseConfigError([(f"--set {override}", f"{'.'.join(parts[:depth])} has {n} "
                                        f"entr{'y' if n == 1 else 'ies'}: {part!r} is not an index of it")])
            idx = int(part)
            if last:
                node[idx] = _parse_value(text, override)
            node = node[idx]
        elif isinstance(node, dict):
            if last:
                node[part] = _parse_value(text, override)
            else:
                node = node.setdefault(part, {})
        else:
            raise CaseConfigError([(f"--set {override}", f"{where.rsplit('.', 1)[0]} is a value, not a table")])


def _members(ann: Any) -> list[type[BaseModel]]:
    """Model classes named by a field annotation (through list, Optional, Annotated, Union)."""
    if inspect.isclass(ann) and issubclass(ann, BaseModel):
        return [ann]
    if get_origin(ann) is Literal:
        return []
    return [m for a in get_args(ann) for m in _members(a)]


def _tag_of(model: type[BaseModel]) -> str | None:
    for f in model.model_fields.values():
        if get_origin(f.annotation) is Literal:
            return get_args(f.annotation)[0]
    return None


def _walk(loc: tuple) -> tuple[list, type[BaseModel] | None, list[type[BaseModel]]]:
    """Strip union tags from a pydantic location; return it, the model owning its last element and
    the candidate models of the value it points to."""
    clean: list = []
    cands: list[type[BaseModel]] = [CaseConfig]
    owner: type[BaseModel] | None = CaseConfig
    for part in loc:
        if isinstance(part, int):
            clean.append(part)
            continue
        if len(cands) > 1:
            chosen = [m for m in cands if _tag_of(m) == part]
            if chosen:
                cands = chosen
                continue
        owner = cands[0] if len(cands) == 1 else None
        clean.append(part)
        cands = _members(owner.model_fields[part].annotation) if owner and part in owner.model_fields else []
    return clean, owner, cands


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, dict):
        return "a table"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _translate(err: dict[str, Any]) -> list[tuple[str, str]]:
    """One pydantic error → (field path, readable message) pairs."""
    typ, ctx, inp = err["type"], err.get("ctx", {}), err.get("input")
    loc, owner, cands = _walk(tuple(err["loc"]))
    path = format_path(loc)
    if isinstance(ctx.get("error"), CaseConfigError):
        return ctx["error"].prefixed(loc)
    if typ == "extra_forbidden":
        allowed = sorted(owner.model_fields) if owner else []
        return [(path, "unknown field" + (f" (allowed: {', '.join(allowed)})" if allowed else ""))]
    if typ == "missing":
        field = owner.model_fields.get(loc[-1]) if owner and loc and isinstance(loc[-1], str) else None
        extra = field.json_schema_extra if field is not None and isinstance(field.json_schema_extra, dict) else {}
        return [(path, str(extra.get("missing", "required field is missing")))]
    if typ in ("union_tag_invalid", "union_tag_not_found"):
        disc = ctx.get("discriminator", "").strip("'")
        tags = [t for t in (_tag_of(m) for m in cands) if t is not None]
        allowed = ", ".join(tags) if tags else str(ctx.get("expected_tags", "")).replace("'", "")
        got = f"unknown {disc} {ctx['tag']!r}" if typ == "union_tag_invalid" else "required field is missing"
        return [(format_path([*loc, disc]), f"{got} (allowed: {allowed})")]
    if typ == "finite_number":
        return [(path, f"must be a finite number, got {_show(inp)}")]
    if typ == "literal_error":
        return [(path, f"expected {ctx.get('expected')}, got {_show(inp)}")]
    kind = typ.split("_")[0]
    if typ.endswith(("_type", "_parsing")) and kind in _KINDS:
        return [(path, f"expected {_KINDS[kind]}, got {_show(inp)}")]
    bounds = {"greater_than": ("gt", ">"), "greater_than_equal": ("ge", ">="),
              "less_than": ("lt", "<"), "less_than_equal": ("le", "<=")}
    if typ in bounds:
        key, op = bounds[typ]
        return [(path, f"must be {op} {ctx.get(key):g}, got {_show(inp)}")]
    if typ == "string_pattern_mismatch":
        return [(path, f"{_show(inp)} does not match {ctx.get('pattern')}")]
    if typ == "too_short":
        return [(path, f"expected at least {ctx.get('min_length')} entries, got {ctx.get('actual_length')}")]
    if typ == "too_long":
        return [(path, f"expected at most {ctx.get('max_length')} entries, got {ctx.get('actual_length')}")]
    msg = err.get("msg", str(err))
    return [(path, msg[len("Value error, "):] if msg.startswith("Value error, ") else msg)]


def validate_config(data: dict[str, Any], source: str | None = None) -> CaseConfig:
    """Validate a parsed case dict; problems are raised as one CaseConfigError (never a pydantic dump)."""
    try:
        return CaseConfig.model_validate(data)
    except ValidationError as exc:
        problems = [p for err in exc.errors() for p in _translate(err)]
        raise CaseConfigError(problems, source=source) from None


def load_case_config(
    source: str | Path,
    *,
    overrides: Iterable[str] = (),
    dx: float | None = None,
    t_end: float | None = None,
) -> CaseConfig:
    """Read a case (file path or built-in name), apply ``overrides`` ("section.key=value"), then
    ``dx`` [m] → particles.dx and ``t_end`` [s] → time.t_end, and validate.

    A shorter ``t_end`` (e.g. a quick test run) also drops the output_times after it and caps
    output_interval, gauge_interval and maps.interval at it, so that the case stays valid.
    """
    path = resolve_case_source(source)
    data = read_case_toml(path)
    try:
        for ov in overrides:
            apply_override(data, ov)
    except CaseConfigError as exc:
        raise exc.with_source(str(path)) from None
    if dx is not None and isinstance(data.setdefault("particles", {}), dict):  # else: reported below
        data["particles"]["dx"] = float(dx)
    if t_end is not None and isinstance(data.setdefault("time", {}), dict):
        tsec = data["time"]
        tsec["t_end"] = float(t_end)
        if isinstance(tsec.get("output_interval"), (int, float)) and not isinstance(tsec["output_interval"], bool):
            tsec["output_interval"] = min(tsec["output_interval"], float(t_end))
        if isinstance(tsec.get("gauge_interval"), (int, float)) and not isinstance(tsec["gauge_interval"], bool):
            tsec["gauge_interval"] = min(tsec["gauge_interval"], float(t_end))
        maps = data.get("maps")
        if isinstance(maps, dict) and isinstance(maps.get("interval"), (int, float)) and not isinstance(
                maps["interval"], bool):
            maps["interval"] = min(maps["interval"], float(t_end))
        if isinstance(tsec.get("output_times"), list):
            tsec["output_times"] = [t for t in tsec["output_times"] if not isinstance(t, (int, float)) or t <= t_end]
    try:
        absolute_data_files(data, path.parent)  # before validation: a mesh's bounds are checked on the file itself
        from floodsph.case.site import place_openings_at_nodes, unplaced_openings  # the site's files place them

        if unplaced_openings(data):
            data = place_openings_at_nodes(data, path.parent, lambda d: validate_config(d, source=str(path)))
    except CaseConfigError as exc:
        raise exc.with_source(str(path)) from None
    cfg = validate_config(data, source=str(path))
    if cfg.coupling is not None:  # the network file is relative to the case file
        network = Path(cfg.coupling.swmm).expanduser()
        network = network if network.is_absolute() else path.parent / network
        if not network.is_file():
            raise CaseConfigError([("coupling.swmm", f"SWMM input file {str(network)!r} not found (the path is "
                                    "relative to the case file)")]).with_source(str(path))
        cfg.coupling.swmm = str(network.resolve())
    return cfg


#: the fields of [[wall]] and [[fluid]] entries that name a data file (a DEM, a mesh, footprints, a bed
#: profile), relative to the case file
DATA_FILE_FIELDS = ("file", "raster")


def absolute_data_files(data: dict[str, Any], base: Path) -> None:
    """Make the data files (:data:`DATA_FILE_FIELDS`) of the parsed [[wall]] and [[fluid]] tables ``data``
    absolute, relative to ``base`` (the case file's folder), before validation: a shape whose validation reads
    its file (a mesh's bounds, case/shapes/mesh.py) finds it wherever floodsph runs from. Anything that is not
    a table or a string is left to the validation to report; a file that is not there, or is not a regular file
    (a FIFO would block the shape that reads it), is a CaseConfigError naming its field."""
    problems = []
    for section in ("wall", "fluid"):
        entries = data.get(section)
        for j, entry in enumerate(entries if isinstance(entries, list) else ()):
            for name in DATA_FILE_FIELDS:
                value = entry.get(name) if isinstance(entry, dict) else None
                if isinstance(value, str) and value:
                    f = Path(value).expanduser()
                    f = f if f.is_absolute() else base / f
                    if not f.is_file():
                        problems.append((f"{section}[{j}].{name}", f"data file {str(f)!r} not found (the path is "
                                         "relative to the case file)" if not f.exists()
                                         else f"{str(f)!r} is not a regular file"))
                        continue
                    entry[name] = str(f.resolve())
    if problems:
        raise CaseConfigError(problems)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):  # an inline table (keys are bare identifiers in the schema)
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


_LAST = ("velocity", "hydrostatic", "layers")


def config_to_toml(cfg: CaseConfig) -> str:
    """The resolved configuration (defaults filled in) as TOML that load_case_config reads back."""
    data = cfg.model_dump(mode="python", exclude_none=True)
    for j, wall in enumerate(data["wall"]):
        wall["layers"] = cfg.wall_layers(j)
        if not wall.get("openings", True):
            del wall["openings"]
    for i, zone in enumerate(data.get("open_boundary", [])):  # resolved layers and inlet tracer, model order
        zone["layers"] = cfg.zone_layers(i)
        if zone["kind"] != "outlet":
            zone["tracer"] = cfg.zone_tracer(i)
        order = [k for k in type(cfg.open_boundary[i]).model_fields if k in zone]
        data["open_boundary"][i] = {k: zone[k] for k in order}
    if not data.get("open_boundary", True):
        del data["open_boundary"]
    for entry in data["fluid"] + data["wall"] + data["gauge"]:  # discriminator first, shared fields last
        tag = "shape" if "shape" in entry else "kind"
        keys = [tag] + [k for k in entry if k not in (tag, *_LAST)] + [k for k in _LAST if k in entry]
        ordered = {k: entry[k] for k in keys}
        entry.clear()
        entry.update(ordered)
    lines = [f"# resolved configuration of case {cfg.case.name!r} (floodsph)"]
    for section, body in data.items():
        entries = body if isinstance(body, list) else [body]
        for entry in entries:
            lines += ["", f"[[{section}]]" if isinstance(body, list) else f"[{section}]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in entry.items()]
    return "\n".join(lines) + "\n"
