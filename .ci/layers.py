"""Checks that every `crate::` path in rust/ points down a layer (or within its own), test modules included."""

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
    "python": {"error", "controls", "dynamics", "optim", "planning"},
}
# The crate root's re-exports, by the layer they come from.
ROOT = {}
lib = pathlib.Path("rust/lib.rs").read_text()
for layer, names in re.findall(r"pub use (\w+)::(.*);", lib):
    for name in re.findall(r"\w+", names.split("::")[-1]):
        ROOT[name] = layer

bad = []
for path in sorted(pathlib.Path("rust").rglob("*.rs")):
    parts = path.relative_to("rust").parts
    layer = parts[0].removesuffix(".rs")
    if layer == "lib":
        continue
    for n, line in enumerate(path.read_text().splitlines(), 1):
        for target in re.findall(r"crate::(\w+)", line):
            used = ROOT.get(target, target)
            if used != layer and used not in ALLOWED[layer]:
                bad.append(f"{path}:{n}: {layer} uses {used} ({line.strip()})")
print("\n".join(bad) or f"layers: every crate:: path in rust/ points down ({len(ALLOWED)} layers)")
sys.exit(1 if bad else 0)
