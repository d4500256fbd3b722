"""Checks the layers of rust/, test modules included: that every `crate::` path points down a layer (or within its
own), that planning's own layers do the same, that no two of planning's files use each other in their code,
directly or through others, and that no function is longer than `MAX_FUNCTION_LINES`."""

import pathlib
import re
import sys

# What each layer may use besides itself; `error` is the shared foundation.
ALLOWED = {
    "error": set(),
    "controls": {"error"},
    "dynamics": {"error", "controls"},
    "optim": {"error"},
    "planning": {"error", "controls", "dynamics", "optim"},
    "closed_loop": {"error", "controls", "dynamics", "optim", "planning"},
    "python": {"error", "controls", "dynamics", "optim", "planning", "closed_loop"},
}
# Planning's layers, the folders of rust/planning/, bottom first: each may use those before it.
PLANNING = ["problem", "derivatives", "solvers", "run"]
# Most lines of a function, from `fn` to its closing brace: a longer one does several jobs.
MAX_FUNCTION_LINES = 100

RUST = pathlib.Path("rust")


def strip(text: str) -> str:
    """`text` with its comments, strings and character literals blanked, its lines kept."""
    blank = re.compile(r"[^\n]")
    out, i = [], 0
    while i < len(text):
        raw = re.compile(r'b?r(#*)"').match(text, i)
        char = re.compile(r"b?'(\\.[^']*|[^\\'])'").match(text, i)
        word = i > 0 and (text[i - 1].isalnum() or text[i - 1] == "_")
        if text.startswith("//", i):
            end = text.find("\n", i)
            end = len(text) if end < 0 else end
        elif text.startswith("/*", i):
            end, depth = i + 2, 1
            while depth:
                depth += text.startswith("/*", end) - text.startswith("*/", end)
                end += 2 if text.startswith(("/*", "*/"), end) else 1
        elif raw and not word:
            end = text.index('"' + raw.group(1), raw.end()) + 1 + len(raw.group(1))
        elif text[i] == '"' or (text.startswith('b"', i) and not word):
            end = text.index('"', i) + 1
            while text[end] != '"':
                end += 2 if text[end] == "\\" else 1
            end += 1
        elif char and not word:
            end = char.end()
        else:
            out.append(text[i])
            i += 1
            continue
        out.append(blank.sub(" ", text[i:end]))
        i = end
    return "".join(out)


def functions(code: str):
    """`(name, first line, lines)` of every function with a body in stripped `code`."""
    for match in re.finditer(r"\bfn\s+(\w+)", code):
        # The body opens at the first `{` outside the signature's brackets; a `;` there ends a declaration.
        at, depth = match.end(), 0
        while code[at] not in "{;" or depth:
            depth += (code[at] in "([") - (code[at] in ")]")
            at += 1
        if code[at] == ";":
            continue
        depth = 0
        for end in range(at, len(code)):
            depth += (code[end] == "{") - (code[end] == "}")
            if depth == 0:
                break
        first = code.count("\n", 0, match.start()) + 1
        yield match.group(1), first, code.count("\n", match.start(), end) + 1


def planning_layer(path: pathlib.Path) -> str | None:
    """The planning layer of a file of rust/planning/ (`None` for planning's own mod.rs)."""
    parts = path.relative_to(RUST / "planning").parts
    return parts[0] if len(parts) > 1 else None


def planning_file(target: str) -> pathlib.Path | None:
    """The file of rust/planning/ that a path `planning::layer::module::...` names, if any."""
    folder = RUST
    for name in target.split("::"):
        if (folder / f"{name}.rs").is_file():
            return folder / f"{name}.rs"
        if not (folder / name / "mod.rs").is_file():
            return None
        folder = folder / name
    return None


# The crate root's re-exports, by the path they come from.
ROOT = {}
lib = (RUST / "lib.rs").read_text()
for path, names in re.findall(r"pub use ((?:\w+::)*)(\w+|\{[^}]*\});", lib):
    for name in re.findall(r"\w+", names):
        ROOT[name] = path + name

bad, long, edges = [], [], {}
for path in sorted(RUST.rglob("*.rs")):
    parts = path.relative_to(RUST).parts
    layer = parts[0].removesuffix(".rs")
    if layer == "lib":
        continue
    text = path.read_text()
    code = strip(text)
    for n, line in enumerate(text.splitlines(), 1):
        for target in re.findall(r"crate::((?:\w+::)*\w+)", line):
            head = target.split("::")[0]
            target = ROOT.get(head, target)
            used = target.split("::")[0]
            if used != layer and used not in ALLOWED[layer]:
                bad.append(f"{path}:{n}: {layer} uses {used} ({line.strip()})")
            if layer != "planning" or used != "planning" or planning_layer(path) is None:
                continue
            own, sub = planning_layer(path), target.split("::")[1] if "::" in target else None
            if sub in PLANNING and PLANNING.index(sub) > PLANNING.index(own):
                bad.append(f"{path}:{n}: planning::{own} uses planning::{sub} ({line.strip()})")
    if layer == "planning":
        for n, line in enumerate(code.splitlines(), 1):
            # A relative path would pass these checks unseen: only a test module's `use super::*` is one.
            if "super::" in line and line.strip() != "use super::*;":
                bad.append(f"{path}:{n}: planning uses a relative path ({line.strip()}); name it from crate::")
            # A use is in the code; a doc comment's link to a file that uses this one is no circle.
            for target in re.findall(r"crate::((?:\w+::)*\w+)", line):
                used_file = planning_file(ROOT.get(target.split("::")[0], target))
                if used_file is not None and used_file != path:
                    edges.setdefault(path, set()).add(used_file)
    for name, first, lines in functions(code):
        if lines > MAX_FUNCTION_LINES:
            long.append(f"{path}:{first}: fn {name} is {lines} lines (at most {MAX_FUNCTION_LINES})")


def cycle_from(start: pathlib.Path) -> list[pathlib.Path] | None:
    """A chain of planning's files from `start` back to itself, if one exists."""
    stack, seen = [(start, [start])], set()
    while stack:
        here, chain = stack.pop()
        for there in sorted(edges.get(here, ())):
            if there == start:
                return [*chain, start]
            if there not in seen:
                seen.add(there)
                stack.append((there, [*chain, there]))
    return None


cycles = {}
for start in sorted(edges):
    chain = cycle_from(start)
    if chain is not None:
        cycles.setdefault(frozenset(chain), " -> ".join(str(p) for p in chain))
bad += [f"planning's files use each other: {chain}" for chain in cycles.values()] + long
print(
    "\n".join(bad)
    or f"layers: every crate:: path in rust/ points down ({len(ALLOWED)} layers, and {len(PLANNING)} in planning), "
    f"no circle among planning's files, no function over {MAX_FUNCTION_LINES} lines"
)
sys.exit(1 if bad else 0)
