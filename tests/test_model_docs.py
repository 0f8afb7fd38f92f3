"""docs/model.md, the model's definition, and the repository's references to it.

- every property key of the `mill_solver` section and of its `crushing_law` section
  (found by walking workflow/schemas/config.schema.yaml, through $ref, allOf/anyOf/oneOf)
  appears in docs/model.md as `key`;
- docs/model.md has the numbered sections the code cites (§1–§6, §4.2), every
  "docs/model.md §N" citation in the repository names a section that exists, and every
  link into docs/model.md from another page points at an existing heading;
- no file tracked by git cites a document outside the repository.
"""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
MODEL = REPO / "docs" / "model.md"
SCHEMA_PATH = REPO / "workflow" / "schemas" / "config.schema.yaml"

# What a file must not hold: a citation of, or path to, a document outside the repository.
# Built from pieces so that this file does not hold them itself.
_OUTSIDE = "SPEC"
FORBIDDEN = (_OUTSIDE + " §", _OUTSIDE + ".md", "../" + "shared")

# Sections the code and docs cite (top level §1–§6, and §4.2).
REQUIRED_SECTIONS = ("1", "2", "3", "4", "5", "6", "4.2")


def _resolve(schema: dict, node: dict, seen: tuple = ()) -> dict:
    """node with a local $ref ("#/a/b") followed (recursively)."""
    ref = node.get("$ref") if isinstance(node, dict) else None
    if ref is None:
        return node
    assert ref.startswith("#/"), f"only local $ref are expected in the schema, got {ref!r}"
    assert ref not in seen, f"$ref cycle through {ref!r}"
    target = schema
    for part in ref[2:].split("/"):
        target = target[part.replace("~1", "/").replace("~0", "~")]
    return _resolve(schema, target, seen + (ref,))


def property_schemas(schema: dict, node: dict, seen: tuple = ()) -> dict:
    """name -> schema of every property a value of `node` may have: the node's own
    `properties`, those of what its $ref names, and those of its allOf/anyOf/oneOf parts."""
    out = {}
    if not isinstance(node, dict):
        return out
    ref = node.get("$ref")
    if ref is not None and ref not in seen:
        out.update(property_schemas(schema, _resolve(schema, {"$ref": ref}), seen + (ref,)))
    for key in ("allOf", "anyOf", "oneOf"):
        for part in node.get(key, []):
            out.update(property_schemas(schema, part, seen))
    out.update(node.get("properties", {}) or {})
    return out


def _schema() -> dict:
    return yaml.safe_load(SCHEMA_PATH.read_text(encoding="utf-8"))


def mill_solver_keys() -> set[str]:
    schema = _schema()
    return set(property_schemas(schema, schema["properties"]["mill_solver"]))


def crushing_law_keys() -> set[str]:
    schema = _schema()
    solver = property_schemas(schema, schema["properties"]["mill_solver"])
    return set(property_schemas(schema, _resolve(schema, solver["crushing_law"])))


def test_every_mill_solver_and_crushing_law_key_is_in_the_model():
    solver, law = mill_solver_keys(), crushing_law_keys()
    # the walk found the sections (a schema reshaped beyond what it follows fails here)
    assert {"M", "c0_per_s", "mixing_l", "grate_size_mm", "crushing_law", "operation",
            "pebble_port_mm", "max_revolutions"} <= solver
    assert {"model", "free_path_ratio", "strength_reference", "protection_ratio",
            "damage_exponent", "min_breakable_size"} <= law
    text = MODEL.read_text(encoding="utf-8")
    missing = sorted(f"mill_solver.{k}" for k in solver if f"`{k}`" not in text)
    missing += sorted(f"mill_solver.crushing_law.{k}" for k in law if f"`{k}`" not in text)
    assert not missing, f"docs/model.md does not name these config keys (as `key`): {missing}"


def model_sections() -> set[str]:
    """Section numbers of the headings of docs/model.md ("## §3 ...", "### §4.2 ...")."""
    found = re.findall(r"^#{2,6}\s+§(\d+(?:\.\d+)*)\s", MODEL.read_text(encoding="utf-8"), flags=re.M)
    return set(found)


def github_anchor(heading: str) -> str:
    """The anchor GitHub gives a heading: lower case, punctuation dropped, spaces to '-'."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def model_anchors() -> set[str]:
    headings = re.findall(r"^#{1,6}\s+(.+?)\s*$", MODEL.read_text(encoding="utf-8"), flags=re.M)
    return {github_anchor(h) for h in headings}


def tracked_files() -> list[Path]:
    """Every file git tracks in this checkout (nothing under .git)."""
    listed = subprocess.run(["git", "-C", str(REPO), "ls-files", "-z"], check=True,
                            capture_output=True).stdout.decode("utf-8", "surrogateescape")
    files = [REPO / name for name in listed.split("\0") if name and not name.startswith(".git/")]
    return [f for f in files if f.is_file()]


def test_model_has_the_sections_that_are_cited():
    sections = model_sections()
    missing = [s for s in REQUIRED_SECTIONS if s not in sections]
    assert not missing, f"docs/model.md has no heading for §{', §'.join(missing)}"
    # top-level sections are §1..§6 in order, each once
    top = re.findall(r"^##\s+§(\d+)\s", MODEL.read_text(encoding="utf-8"), flags=re.M)
    assert top == ["1", "2", "3", "4", "5", "6"], f"top-level sections of docs/model.md: {top}"
    # every "model.md §N" citation anywhere in the repository names an existing section
    cited = {}
    for path in tracked_files():
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for number in re.findall(r"model\.md\s+§(\d+(?:\.\d+)*)", text):
            cited.setdefault(number, path.relative_to(REPO).as_posix())
    unknown = {n: where for n, where in cited.items() if n not in sections}
    assert not unknown, f"citations of sections docs/model.md does not have (section: first file): {unknown}"


def test_links_into_the_model_point_at_existing_headings():
    anchors = model_anchors()
    assert "3-segregation-and-mixing" in anchors  # the anchor rule matches the headings' form
    broken = []
    for page in sorted((REPO / "docs").glob("*.md")):
        for anchor in re.findall(r"\]\((?:\./)?model\.md#([^)\s]+)\)", page.read_text(encoding="utf-8")):
            if anchor not in anchors:
                broken.append(f"{page.name}: #{anchor}")
    assert not broken, f"links to headings docs/model.md does not have: {broken}"


def test_no_file_cites_a_document_outside_the_repository():
    files = tracked_files()
    assert len(files) > 10, "git ls-files listed (almost) nothing: not a checkout of the repository?"
    offenders = []
    for path in files:
        data = path.read_bytes()
        for needle in FORBIDDEN:
            if needle.encode("utf-8") in data:
                lines = [n for n, line in enumerate(data.split(b"\n"), 1) if needle.encode("utf-8") in line]
                offenders.append(f"{path.relative_to(REPO).as_posix()}: {needle!r} on line(s) {lines[:5]}")
    assert not offenders, ("files cite a document outside the repository (cite docs/model.md instead):\n"
                           + "\n".join(offenders))
