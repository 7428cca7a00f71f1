#!/usr/bin/env bash
# `cmake --install` into a temporary prefix, then the installed grainlab, started from another directory, must
# find its default job and the sand asset under that prefix (not in the source or build tree): `grainlab run
# --check` with no config validates assets/triaxial/dense_300kPa.toml and ../cuxhaven_sand.toml from
# PREFIX/share/grainlab. Usage: install_check.sh BUILD_DIR WORK_DIR   (exit 0 pass, 1 fail)
set -euo pipefail
build=$1
work=$2
rm -rf "$work"
mkdir -p "$work/elsewhere"
prefix="$work/prefix"
cmake --install "$build" --prefix "$prefix" > "$work/install.log"
fail() { echo "FAIL: $*"; exit 1; }
for f in bin/grainlab share/grainlab/assets/triaxial/dense_300kPa.toml share/grainlab/assets/cuxhaven_sand.toml \
         share/grainlab/docs/config.md share/grainlab/README.md; do
  [ -f "$prefix/$f" ] || fail "$f not installed under $prefix"
done
# Moving the prefix must not matter: the program looks relative to its executable.
mv "$prefix" "$work/moved"
prefix="$work/moved"
cd "$work/elsewhere"
rc=0
"$prefix/bin/grainlab" run --check > out.txt 2> err.txt || rc=$?
cat err.txt
[ "$rc" -eq 0 ] || fail "installed grainlab run --check exited $rc"
grep -q "^grainlab: $prefix/share/grainlab/assets/triaxial/dense_300kPa.toml: every input is valid" err.txt ||
  fail "the default job was not taken from $prefix/share/grainlab"
[ -z "$(ls -A "$work/elsewhere" | grep -v -e '^out.txt$' -e '^err.txt$')" ] || fail "--check wrote files in the working directory"
# A lone copy of the binary has no default job: a clear input error (exit 2), not the source tree's.
mkdir -p "$work/lone"
cp "$prefix/bin/grainlab" "$work/lone/grainlab"
rc=0
"$work/lone/grainlab" run --check > /dev/null 2> lone.txt || rc=$?
[ "$rc" -eq 2 ] && grep -q "default job is not installed" lone.txt || fail "a lone binary gave exit $rc: $(cat lone.txt)"
echo "install: ok ($prefix)"
