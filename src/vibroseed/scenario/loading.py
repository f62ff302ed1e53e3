"""Reading and writing scenarios: TOML files, ``--set`` overrides, validation messages.

Every invalid input raises :class:`~vibroseed.scenario.schema.ScenarioError`, whose message
names the key, the value given and what is allowed.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import BaseModel, ValidationError

from vibroseed.scenario.contact_models import MODELS
from vibroseed.scenario.schema import Scenario, ScenarioError, n_seeds


def _format_errors(err: ValidationError, prefix: str = "") -> str:
    lines = []
    for e in err.errors():
        parts = [str(x) for x in e["loc"] if not str(x).startswith("function-after")]
        # a contact section's model tag (the discriminated union's branch) is not a key: drop it
        model = next((p for k, p in enumerate(parts) if k >= 2 and parts[0] == "contact" and p in MODELS), None)
        if model is not None:
            parts.remove(model)
        loc = ".".join(parts)
        key = ".".join(x for x in (prefix, loc) if x) or "(scenario)"
        value = e.get("input")
        msg = e["msg"]
        if e["type"] == "union_tag_invalid":  # an unknown contact model
            tag = (e.get("ctx") or {}).get("tag")
            key = f"{key}.model"
            shown, value = f" = {tag!r}", None
            msg = f"no such contact model; allowed: {', '.join(repr(m) for m in MODELS)}"
            lines.append(f"{key}{shown}: {msg}")
            continue
        if e["type"] == "extra_forbidden":
            if model is not None:
                allowed = ", ".join(sorted(MODELS[model].schema.model_fields))
                msg = f"not a key of contact model {model!r}; allowed: {allowed}"
            else:
                section = _section_for(key.rsplit(".", 1)[0] if "." in key else "")
                allowed = ", ".join(sorted(section.model_fields)) if section else "?"
                msg = f"unknown key; allowed here: {allowed}"
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        shown = "" if isinstance(value, dict) else f" = {value!r}"
        if key.endswith("(scenario)") or not loc:
            lines.append(msg)  # whole-scenario checks name their keys themselves
        else:
            lines.append(f"{key}{shown}: {msg}")
    return "invalid scenario:\n  " + "\n  ".join(lines)


def _section_for(dotted: str) -> type[BaseModel] | None:
    model: type[BaseModel] = Scenario
    if not dotted:
        return model
    for part in dotted.split("."):
        field = model.model_fields.get(part)
        if field is None:
            return None
        ann = field.annotation
        candidates = [ann] + list(getattr(ann, "__args__", ()))
        sub = next((c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)), None)
        if sub is None:
            return None
        model = sub
    return model


def scenario_from_dict(data: dict[str, Any]) -> Scenario:
    """Validate a nested dict (as read from TOML) into a :class:`Scenario`."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(_format_errors(err)) from None


def load_scenario(path: str | Path | None = None, overrides: list[str] | None = None) -> Scenario:
    """Read a TOML scenario (``None``: the built-in paper scenario) and apply ``--set`` overrides."""
    data: dict[str, Any] = {}
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise ScenarioError(f"scenario file {str(p)!r} does not exist")
        try:
            data = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as err:
            raise ScenarioError(f"scenario file {str(p)!r} is not valid TOML: {err}") from None
        _mesh_files_beside(data, p.parent)
    apply_overrides(data, overrides or [])
    return scenario_from_dict(data)


def _mesh_files_beside(data: dict[str, Any], folder: Path) -> None:
    """A mesh's relative ``file`` (and motion ``table``), and the suction's ``field_file`` and ``airflow_file``, are
    relative to the scenario file's folder (made absolute here,
    so the resolved scenario runs from anywhere; one given with ``--set`` is relative to the
    working folder)."""
    suction = data.get("suction")
    if isinstance(suction, dict):
        for key in ("field_file", "airflow_file"):
            value = suction.get(key)
            if isinstance(value, str) and value != "builtin" and not Path(value).is_absolute():
                suction[key] = str((folder / value).resolve())
    meshes = data.get("meshes")
    if not isinstance(meshes, dict):
        return
    for mesh in meshes.values():
        if not isinstance(mesh, dict):
            continue
        if isinstance(mesh.get("file"), str) and not Path(mesh["file"]).is_absolute():
            mesh["file"] = str((folder / mesh["file"]).resolve())
        motion = mesh.get("motion")
        if (
            isinstance(motion, dict)
            and isinstance(motion.get("table"), str)
            and not Path(motion["table"]).is_absolute()
        ):
            motion["table"] = str((folder / motion["table"]).resolve())


def parse_override(text: str) -> tuple[list[str], Any]:
    """``"section.key=value"`` -> (["section", "key"], value); the value is read as TOML, else a string."""
    if "=" not in text:
        raise ScenarioError(f"--set {text!r}: expected section.key=value")
    key, raw = text.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if len(parts) < 2 or not all(parts):
        raise ScenarioError(f"--set {text!r}: key {key!r} must be section.key (e.g. vibration.frequency)")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return parts, value


def apply_overrides(data: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Apply ``--set`` overrides in place to a nested scenario dict."""
    for text in overrides:
        parts, value = parse_override(text)
        node = data
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ScenarioError(f"--set {text!r}: {part!r} is a value, not a section")
            node = child
        node[parts[-1]] = value
    return data


def with_overrides(s: Scenario, overrides: list[str]) -> Scenario:
    """A copy of ``s`` with ``--set``-style overrides applied and re-validated."""
    data = s.model_dump(exclude_none=True)
    for text in overrides:
        parts, _ = parse_override(text)
        if parts[-1] == "restitution" and parts[0] == "contact":  # restitution replaces damping
            pair = data.get("contact", {}).get(parts[1], {})
            pair.pop("cn", None)
            pair.pop("ct", None)
    apply_overrides(data, overrides)
    return scenario_from_dict(data)


def dump_scenario(s: Scenario) -> str:
    """The resolved scenario as TOML (keys left at ``None`` are omitted)."""
    data = s.model_dump(exclude_none=True)
    if s.seed.mass is None and s.seed.density is None:
        data["seed"]["mass"] = s.seed_mass  # write the resolved default explicitly
    if s.bed.layers is None:
        data["bed"]["seeds"] = n_seeds(s)
    return tomli_w.dumps(data)
