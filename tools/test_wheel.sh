#!/usr/bin/env bash
# Installs a built wheel into a fresh virtual environment and runs the Python test suite against
# it, with no Rust toolchain on the PATH (a user's machine). The wheel workflow
# (.github/workflows/wheels.yml) runs this on every platform it builds for; run it here as
#
#     maturin build --profile dist --out dist && tools/test_wheel.sh dist
#
# Arguments: the folder holding the wheel; optional extra pip arguments after it.
set -euo pipefail
dist=$(cd "${1:?usage: tools/test_wheel.sh DIST_DIR [pip args]}" && pwd)
shift
root=$(cd "$(dirname "$0")/.." && pwd)
python=${PYTHON:-python3}
venv=$(mktemp -d)/venv
"$python" -m venv "$venv"
case "$(uname -s)" in
    MINGW* | MSYS* | CYGWIN*) bin="$venv/Scripts" ;;
    *) bin="$venv/bin" ;;
esac
"$bin/python" -m pip install -q --upgrade pip
# The wheel from DIST_DIR only (never a build from source), with the test extras from the index.
"$bin/python" -m pip install -q --only-binary harpy-rs --find-links "$dist" "harpy-rs[test]" "$@"
# No cargo, rustc or maturin reachable: the wheel must stand alone.
clean_path=$(printf '%s' "$PATH" | tr ':' '\n' | grep -v -e '\.cargo' -e 'rustup' | paste -sd: -)
# From a copy of the tree without the package's source (python/) and the build folders, so
# that nothing but the wheel can be imported; the tests read README.md, Cargo.toml and the like.
work=$(mktemp -d)
tar -C "$root" --exclude=./python --exclude=./target --exclude=./site --exclude=./.git --exclude=./dist \
    --exclude='*/__pycache__' -cf - . | tar -C "$work" -xf -
cd "$work"
PATH="$bin:$clean_path" "$bin/python" - <<'PY'
import shutil, sys
import harpy_rs
assert "site-packages" in harpy_rs.__file__, harpy_rs.__file__
assert shutil.which("cargo") is None and shutil.which("rustc") is None, "Rust is on the PATH"
print("testing", harpy_rs.__file__, harpy_rs.__version__, harpy_rs._core.BUILD_TARGET, "on Python", sys.version.split()[0])
PY
PATH="$bin:$clean_path" "$bin/python" -m pytest -q -p no:cacheprovider tests
