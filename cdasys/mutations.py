"""The mutation generator of the fuzzer (cdasys/fuzz.py, docs/robustness.md).

A mutant is one model of `models/` (an example or an engine netlist) with one or two
changes to one of its files, or `--set` overrides: on the text (a value replaced by a
hostile one, a line deleted, duplicated, moved, indented or cut, a character inserted),
on the parsed document (a section of the wrong shape, a key misspelt or deleted, a type
or a port changed, an overlay, subsystem, start, binding, experiment or library entry
added), or a bomb (aliases, nesting, long text, big numbers, exponent towers).
Deterministic: mutant i of seed s is always the same.
"""

from __future__ import annotations

import random
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def _models() -> Path:
    """The models the campaign mutates: the source checkout's models/ (an editable
    install), else models/ of the working folder (a checkout with cdasys installed into
    site-packages, as CI runs the tests), else $CDASYS_MODELS."""
    import os
    for p in (os.environ.get("CDASYS_MODELS"), Path(__file__).resolve().parent.parent /
              "models", Path.cwd() / "models"):
        if p and (Path(p) / EXAMPLES[0][0]).is_file():
            return Path(p)
    return Path.cwd() / "models"


#: (main file, the files it reads) relative to models/
EXAMPLES = [
    ("examples/two_inertias.yaml", []),
    ("examples/gear_train.yaml", []),
    ("examples/orifice_discharge.yaml", []),
    ("examples/shaft_line.yaml", ["examples/lib/shaft_segment.yaml"]),
]
ENGINES = [
    ("normal.yaml", ["lib/engine_base.yaml", "lib/cylinder_unit.yaml"]),
    ("cda.yaml", ["lib/engine_base.yaml"]),
    ("mode_switch.yaml", ["lib/engine_base.yaml"]),
    ("examples/na_variant.yaml", ["lib/engine_base.yaml", "lib/cylinder_unit.yaml"]),
]
MODELS = _models()
HOSTILE = [
    ".inf", "-.inf", ".nan", "1e400", "-1e400", "Infinity kg*m^2", "nan s", "inf s", "0",
    "-1", "0 s", "-1 s", "1e-300", "1" + "0" * 400, "9**9**9", "9**9**9 kg*m^2",
    "2 ** 2 ** 40", "(2**50)**64 m", "1 / 0 m", "$nope", "$J / 0", "2 * $J", "[", "]", "{",
    "}", "~", "null", "true", "no", "[]", "{}", "[1, 2]", "[1, 2, 3] rad", "!!set {a: 1}",
    "!!binary aGk=", "!!omap [a: 1]", "!foo bar", "2001-01-01", "0x10", "1_000", "0o7",
    "'  '", "\u00e9\u00e8", "1 Ohm", "1 kg*m^2", "1 rad", "3 m", "1 degC", "-300 degC",
    "1 deg", "10 rpm", "1 bar", "a.b", "a.b.c.d", "*undefined", "&anchor x", "- x",
    "x: y", "1 " + "m*" * 2000 + "m", "x" * 5000, "1 (((((((((((((((((((((((m)))))))))))))"
    "))))))))))", "1 m^999", "1 m**-999", "12 mm; rm -rf /", "'1 s'", '"1 s"', "1e308 kg",
    "1e-320 s", "ports.1", "ports[0]", "ports[9999999999]", "flange_z", "[a.b]",
    "[[a.b, c.d]]", "{a: b}",
]
TYPES = ["Inertia", "Inertai", "Spring", "Torque", "Volume", "Orifice", "Ground", "Gain",
         "Add", "Constant", "Step", "Fixed", "Battery", "Resistor", "EngineControl",
         "Cylinder", "Segment", "CylinderUnit", "Nope", ""]
SECTIONS = ["components", "connections", "parameters", "subsystems", "ports", "experiment",
            "remove", "disconnect", "extends", "library", "plots", "summary", "report",
            "study", "description"]
SHAPES: list[Any] = [None, "x", 3, [], {}, ["x"], {"x": 1}, [["a.b", "c.d"]], [[]], True]
EXPERIMENT = ["stop_time", "start_time", "output_interval", "rtol", "atol", "cycles",
              "max_num_steps", "output_angle", "stop_angle", "domain", "crank", "solver",
              "outputs", "compiled"]


@dataclass
class Mutant:
    index: int
    model: str                       # the main file, relative to models/
    file: str                        # the file changed, relative to models/
    text: str | None                 # its new text (None: unchanged)
    sets: list[str] = field(default_factory=list)
    how: str = ""


# ----------------------------------------------------------------------- mutations


def _scalars(text: str) -> list[Any]:
    try:
        return [t for t in yaml.scan(text, Loader=_LOADER)
                if isinstance(t, yaml.ScalarToken)]
    except (yaml.YAMLError, RecursionError):
        return []


def _replace_scalar(rng: random.Random, text: str) -> tuple[str, str]:
    toks = _scalars(text)
    if not toks:
        return text + "\n" + rng.choice(HOSTILE), "append"
    t = rng.choice(toks)
    new = rng.choice(HOSTILE + [t.value[::-1], t.value + "x", t.value[:-1], "'" + t.value])
    if rng.random() < 0.3 and t.plain:
        new = repr(new).replace("\\\\", "\\")  # quoted
    a, b = t.start_mark.index, t.end_mark.index
    return text[:a] + new + text[b:], f"value {t.value[:20]!r} -> {new[:30]!r}"


def _line_op(rng: random.Random, text: str) -> tuple[str, str]:
    lines = text.splitlines()
    if not lines:
        return text, "empty"
    i = rng.randrange(len(lines))
    op = rng.choice(["delete", "duplicate", "swap", "indent", "dedent", "cut"])
    if op == "delete":
        del lines[i]
    elif op == "duplicate":
        lines.insert(i, lines[i])
    elif op == "swap":
        j = rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "indent":
        lines[i] = "  " + lines[i]
    elif op == "dedent":
        lines[i] = lines[i].lstrip()
    else:
        return text[: rng.randrange(len(text) + 1)], "cut"
    return "\n".join(lines) + "\n", f"line {i + 1} {op}"


def _char_op(rng: random.Random, text: str) -> tuple[str, str]:
    pos = rng.randrange(len(text) + 1)
    ins = rng.choice(["[", "]", "{", "}", ":", ",", "-", "&a ", "*a", "!!set ", "\t", "'",
                      '"', "#", "|", ">", "?", "%", "@", "`", "\x00", "\ufeff", "\r", "*",
                      " ", "\n", "\n  ", "$", "."])
    return text[:pos] + ins + text[pos:], f"insert {ins!r} at {pos}"


def _typo(rng: random.Random, word: str) -> str:
    if not word:
        return "x"
    i = rng.randrange(len(word))
    c = rng.choice("abcdefghijklmnopqrstuvwxyz_.0")
    return rng.choice([word[:i] + word[i + 1:], word[:i] + c + word[i:],
                       word[:i] + c + word[i + 1:], word + word[-1]])


def _pick(rng: random.Random, d: Any) -> tuple[Any, Any] | None:
    """A random (container, key) inside a parsed document."""
    spots: list[tuple[Any, Any]] = []

    def walk(x: Any, depth: int) -> None:
        if depth > 6:
            return
        if isinstance(x, dict):
            for k in list(x):
                spots.append((x, k))
                walk(x[k], depth + 1)
        elif isinstance(x, list):
            for i in range(len(x)):
                spots.append((x, i))
                walk(x[i], depth + 1)

    walk(d, 0)
    return rng.choice(spots) if spots else None


def _tree_op(rng: random.Random, text: str) -> tuple[str, str]:
    try:
        doc = yaml.load(text, Loader=_LOADER) if len(text) < 100_000 else None
    except (yaml.YAMLError, RecursionError):
        return _char_op(rng, text)
    if not isinstance(doc, dict):
        return _char_op(rng, text)
    op = rng.choice(["shape", "delete", "typo_key", "value", "type", "port", "section",
                     "overlay", "subsystem", "start", "binding", "experiment", "library"])
    how = op
    comps = doc.get("components") if isinstance(doc.get("components"), dict) else {}
    names = list(comps)
    if op == "shape":
        k = rng.choice(SECTIONS)
        doc[k] = rng.choice(SHAPES)
        how = f"{k} -> {doc[k]!r}"
    elif op in ("delete", "typo_key", "value"):
        spot = _pick(rng, doc)
        if spot is not None:
            c, k = spot
            if op == "delete":
                del c[k]
            elif op == "typo_key" and isinstance(c, dict):
                c[_typo(rng, str(k))] = c.pop(k)
            else:
                c[k] = rng.choice(HOSTILE + SHAPES)
            how = f"{op} {k!r}"
    elif op == "type" and names:
        n = rng.choice(names)
        if isinstance(comps[n], dict):
            comps[n]["type"] = rng.choice(TYPES + [_typo(rng, str(comps[n].get("type")))])
    elif op == "port":
        conns = doc.get("connections")
        if isinstance(conns, list) and conns and isinstance(conns[0], list):
            c = rng.choice(conns)
            if isinstance(c, list) and c:
                i = rng.randrange(len(c))
                r = str(c[i])
                c[i] = rng.choice([_typo(rng, r), r.replace("[", ".").replace("]", ""),
                                   re.sub(r"\.(\d+)$", r"[\1]", r), r + ".x", r + "[2]",
                                   r.split(".")[0], rng.choice(names or ["x"]) + "." +
                                   r.split(".")[-1]])
                if rng.random() < 0.2:
                    c.append(c[0])
    elif op == "section":
        doc[_typo(rng, rng.choice(SECTIONS))] = rng.choice(SHAPES)
    elif op == "overlay":
        k = rng.choice(["remove", "disconnect", "extends"])
        doc[k] = rng.choice([names[:1], [[f"{n}.flange_a", f"{n}.flange_b"] for n in
                                         names[:1]], "J2", ["nope"], "nope.yaml", "lib",
                             ["lib/"], [[names[0] + ".ports.1", "x.y"]] if names else []])
    elif op == "subsystem":
        doc.setdefault("subsystems", {})
        if isinstance(doc["subsystems"], dict):
            doc["subsystems"]["Sub"] = rng.choice(["lib", "nope.yaml", "examples", "cda.yaml",
                                                   "lib/shaft_segment.yaml", "../x.yaml"])
        if isinstance(doc.get("components"), dict):
            doc["components"]["sub"] = {"type": "Sub"}
    elif op == "start" and names:
        n = rng.choice(names)
        if isinstance(comps[n], dict):
            comps[n]["start"] = rng.choice([{"w": "1 rad/s"}, {"phi": "1 rad"},
                                            {"mass.w": "1 rad/s"}, {"masss.w": "1 rad/s"},
                                            {"p": ".nan Pa"}, {"x": 1}, "w", [1]])
    elif op == "binding" and names:
        n = rng.choice(names)
        if isinstance(comps[n], dict):
            p = comps[n].get("params")
            comps[n]["params"] = p if isinstance(p, dict) else {}
            comps[n]["params"][rng.choice(["masss.J", "mass.JJ", "mass.J", "J", "x.y.z",
                                           "compliance.c", "cyl.B", "cyl.BB"])] = \
                rng.choice(["5 kg*m^2", "1", ".inf", "$J"])
    elif op == "experiment":
        e = doc.get("experiment")
        doc["experiment"] = e = e if isinstance(e, dict) else {}
        e[rng.choice(EXPERIMENT)] = rng.choice(HOSTILE + ["0 s", "1 s", "1e-9 s", "0.5",
                                                          "crank", "time", "idas", "cvodes",
                                                          "crank.phi", "J1.phi", "2.5"])
    elif op == "library":
        doc["library"] = rng.choice([["nope.py"], ["lib"], "x.py", [1], ["lib/"]])
    try:
        return yaml.dump(doc, Dumper=_DUMPER, sort_keys=False, allow_unicode=True), how
    except (yaml.YAMLError, RecursionError):
        return text, "undumpable"


def _bomb(rng: random.Random, text: str) -> tuple[str, str]:
    kind = rng.choice(["alias", "nest", "long", "int", "pow", "recursive", "flow"])
    if kind == "alias":
        n = rng.randint(5, 12)
        lines = ["  a0: &a0 [x, x, x, x, x, x, x, x, x]"]
        lines += [f"  a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]"
                  for i in range(1, n)]
        return text + "\nreport:\n" + "\n".join(lines) + "\n", f"alias bomb {n}"
    if kind == "nest":
        n = rng.choice([40, 200, 1000, 5000])
        return text + "\nreport: {x: " + "[" * n + "]" * n + "}\n", f"nest {n}"
    if kind == "long":
        n = rng.choice([10_000, 200_000, 1_000_000])
        return _replace_at_value(rng, text, "1 " + "m" * n), f"long {n}"
    if kind == "int":
        return _replace_at_value(rng, text, "1" * rng.choice([19, 400, 5000])), "int"
    if kind == "pow":
        return _replace_at_value(rng, text, rng.choice(["2 ** 2 ** 40", "9**9**9 kg*m^2",
                                                        "10 ** 10 ** 10 s"])), "pow"
    if kind == "recursive":
        return text + "\nreport: &r [*r]\n", "recursive alias"
    return text + "\nreport: {a: &x [1, 2], b: *x, c: [*x, *x]}\n", "aliases"


def _replace_at_value(rng: random.Random, text: str, new: str) -> str:
    toks = [t for t in _scalars(text) if t.plain and re.match(r"^-?\d", t.value)]
    if not toks:
        return text
    t = rng.choice(toks)
    return text[: t.start_mark.index] + new + text[t.end_mark.index:]


def _sets(rng: random.Random, names: list[str]) -> list[str]:
    out = []
    for _ in range(rng.randint(1, 2)):
        if rng.random() < 0.4:
            k = "experiment." + rng.choice(EXPERIMENT)
        else:
            k = rng.choice(names + ["J3.J", "x", "", "a b", "J1..J", "1x.y"]) if names \
                else "x.y"
        v = rng.choice(HOSTILE + ["0.5 kg*m^2", "1 s", "[" * 2000, "2"])
        out.append(f"{k}={v}" if rng.random() > 0.05 else k)
    return out


OPS = [(_replace_scalar, 5), (_tree_op, 5), (_line_op, 2), (_char_op, 2), (_bomb, 1)]


def mutate(rng: random.Random, text: str) -> tuple[str, str]:
    """One or two mutations of a YAML text: (new text, what was done)."""
    hows = []
    for _ in range(1 if rng.random() < 0.7 else 2):
        op = rng.choices([o for o, _ in OPS], [w for _, w in OPS])[0]
        try:
            text, how = op(rng, text)
        except Exception:  # noqa: BLE001 - the generator's own parse of a mutant
            op = _char_op
            text, how = op(rng, text)
        hows.append(f"{op.__name__[1:]}: {how}")
    return text, "; ".join(hows)


def mutants(n: int, seed: int, models: list[tuple[str, list[str]]],
            set_names: dict[str, list[str]] | None = None, start: int = 0
            ) -> Iterator[Mutant]:
    """`n` mutants of the given models, deterministic for a seed."""
    for i in range(start, start + n):
        rng = random.Random(f"{seed}:{i}")
        main, deps = models[i % len(models)]
        file = main if not deps or rng.random() < 0.7 else rng.choice(deps)
        sets: list[str] = []
        if rng.random() < 0.15:
            sets = _sets(rng, (set_names or {}).get(main, []))
            text = None if rng.random() < 0.7 else mutate(rng, (MODELS / file).read_text())[0]
            yield Mutant(i, main, file, text, sets, "--set " + " ".join(s[:40] for s in sets))
            continue
        text, how = mutate(rng, (MODELS / file).read_text())
        yield Mutant(i, main, file, text, sets, how)
