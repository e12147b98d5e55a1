"""The package's layers (issue 12 item 5): the numerical core (`transient.core`) imports
no input/output module and no user-facing tool, and importing it sets no global option."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

OUTER = ("transient.scenario", "transient.output", "transient.runner", "transient.check",
         "transient.study", "transient.validity", "transient.plot", "transient.cli",
         "transient.sweep", "transient.batch", "transient.model", "h5py", "matplotlib")


def test_core_imports_no_io_and_no_tools():
    """What `import transient.core` loads beyond `import transient` (the package's own
    light names: scenario parsing) holds no outer module."""
    code = ("import json, sys; import transient; base = set(sys.modules); import transient.core; "
            "print(json.dumps(sorted(set(sys.modules) - base)))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    loaded = set(json.loads(r.stdout.strip().splitlines()[-1]))
    bad = sorted(m for m in loaded if m in OUTER or m.split(".")[0] in ("h5py", "matplotlib"))
    assert not bad, f"transient.core pulled in {bad}"
    assert {"transient.core.stepper", "transient.core.layer", "transient.core.model"} <= loaded


def test_core_files_import_only_core_or_libraries():
    """Statically: no module of transient/core imports from outside the core package
    (relative imports with '..' or absolute 'transient.'/'steady' imports)."""
    import ast

    for path in (ROOT / "transient" / "core").glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                mod = node.module or ""
                assert node.level <= 1, f"{path.name}: relative import beyond the core ({'.' * node.level}{mod})"
                assert not mod.startswith(("transient", "steady")), f"{path.name}: imports {mod}"
            elif isinstance(node, ast.Import):
                for a in node.names:
                    assert not a.name.startswith(("transient", "steady", "h5py", "matplotlib")), \
                        f"{path.name}: imports {a.name}"
