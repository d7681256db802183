#!/usr/bin/env bash
# The static checks, apart from the tests: ruff (lint and format, pyproject.toml's [tool.ruff]),
# mypy over the package ([tool.mypy]), stubtest of python/replaycore/_core.pyi against the
# compiled module, clang-format (.clang-format) on the C++ core and bindings, the layering
# contracts (lint-imports, [tool.importlinter]), the generated regions (scripts/generate.py) and
# the strict documentation build (mkdocs.yml). Every check runs; the script fails if any failed.
#
# Usage: bash scripts/lint.sh   (from any folder; needs the dev extra: pip install ".[dev]")
# Fix what it reports with `ruff format`, `ruff check --fix`, `clang-format -i` and
# `python scripts/generate.py`.
set -uo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python}"
SCRATCH="$(mktemp -d)"
trap 'rm -rf "$SCRATCH"' EXIT
PYTHON_PATHS=(python tests bench scripts examples)
failed=()

check() {  # check NAME COMMAND...: runs the command, prints its output only when it fails
  local name="$1"
  shift
  if output="$("$@" 2>&1)"; then
    echo "ok      $name"
  else
    echo "FAILED  $name"
    echo "$output" | tail -n 60
    failed+=("$name")
  fi
}

# The package the checks read: stubtest imports the compiled module from where Python finds it;
# in a source checkout, mypy and stubtest are pointed at python/ (mypy refuses site-packages).
PACKAGE_ROOT="$("$PYTHON" -c 'import pathlib, replaycore; print(pathlib.Path(replaycore.__file__).resolve().parent.parent)')"
STUB_ENV=()
if [ "$(basename "$PACKAGE_ROOT")" != site-packages ]; then
  STUB_ENV=(env "PYTHONPATH=$PACKAGE_ROOT" "MYPYPATH=$PACKAGE_ROOT")
fi
stubtest() {  # from a scratch folder, so mypy's cache stays out of the repository
  (cd "$SCRATCH" && "${STUB_ENV[@]}" "$PYTHON" -m mypy.stubtest --strict-type-check-only --concise replaycore._core)
}
docs_build() {  # strict: every nav page exists, every link and anchor resolves, every docstring parses
  NO_MKDOCS_2_WARNING=1 "$PYTHON" -m mkdocs build --strict --site-dir "$SCRATCH/site" &&
    grep -q "Draws <code>batch_size</code> transitions" "$SCRATCH/site/reference/buffers/index.html"
}
CPP_SOURCES=()
while IFS= read -r source; do CPP_SOURCES+=("$source"); done < <(find cpp -name '*.hpp' -o -name '*.cpp' | sort)
CLANG_FORMAT="$(command -v clang-format || true)"

check "ruff check" "$PYTHON" -m ruff check "${PYTHON_PATHS[@]}"
check "ruff format" "$PYTHON" -m ruff format --check "${PYTHON_PATHS[@]}"
check "mypy" "$PYTHON" -m mypy --cache-dir "$SCRATCH/mypy"
check "stubtest" stubtest
check "clang-format" "${CLANG_FORMAT:-clang-format}" --dry-run --Werror "${CPP_SOURCES[@]}"
check "import layering" "$PYTHON" -c 'import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())'
check "generated regions" "$PYTHON" scripts/generate.py --check
check "docs build" docs_build

if [ "${#failed[@]}" -gt 0 ]; then
  echo "lint: ${#failed[@]} failed: ${failed[*]}"
  exit 1
fi
echo "lint: every check passed"
