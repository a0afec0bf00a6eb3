#!/bin/sh
# check.sh - install what the tests need (Debian), then build and test flowcal every
# way CI does: gcc and clang, float and double, the sanitizers, the installed package
# and the README's example. This is the README's test command and what .ci/run runs.
set -eu
cd "$(dirname "$0")/.."
root=$(pwd)
out=${FLOWCAL_CHECK_DIR:-$root/build-check}
jobs=$(nproc 2>/dev/null || echo 2)

need=""
for pkg in cmake gcc g++ clang libcmocka-dev libeigen3-dev liblapacke-dev pkg-config lcov \
    valgrind; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need="$need $pkg"
done
if [ -n "$need" ]; then
    echo "== installing:$need"
    sudo_=""
    [ "$(id -u)" -eq 0 ] || sudo_=sudo
    $sudo_ apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo_ apt-get install -y -qq $need >/dev/null
fi

run_config() { # name, cmake args...
    name=$1
    shift
    echo "== $name"
    cmake -S "$root" -B "$out/$name" -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" >/dev/null
    cmake --build "$out/$name" -j "$jobs" >/dev/null
    ctest --test-dir "$out/$name" --output-on-failure -j "$jobs"
}

for cc in gcc clang; do
    for real in double float; do
        CC=$cc CXX=$( [ $cc = gcc ] && echo g++ || echo clang++ ) \
            run_config "$cc-$real" -DFLOWCAL_REAL=$real
    done
done

# The LAPACKE eigen-solver backend: the whole suite again, oracle included.
for real in double float; do
    CC=gcc CXX=g++ run_config "lapacke-$real" -DFLOWCAL_REAL=$real \
        -DFLOWCAL_EIGENSOLVER=lapacke
done

# The Eigen oracle's per-kernel lines (it ran above; this shows its figures).
for cfg in gcc-double gcc-float lapacke-double lapacke-float; do
    echo "== oracle ($cfg)"
    ctest --test-dir "$out/$cfg" -L oracle -V | grep -E ': oracle |: [0-9]+ passed'
done

# Static analysis (cppcheck with the MISRA addon as information, clang-tidy, exported
# symbols) and a bounded fuzz run of every target.
echo "== static analysis"
sh "$root/tools/static_analysis.sh"
echo "== fuzz"
sh "$root/tools/fuzz.sh" "${FLOWCAL_FUZZ_SECONDS:-60}"

# AddressSanitizer + UndefinedBehaviorSanitizer, no recovery.
san="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
for real in double float; do
    CC=gcc CXX=g++ run_config "asan-$real" -DFLOWCAL_REAL=$real \
        -DCMAKE_C_FLAGS="$san" -DCMAKE_CXX_FLAGS="$san" \
        -DCMAKE_EXE_LINKER_FLAGS="$san"
done

# valgrind memcheck over every unit test (gcc, double).
echo "== valgrind memcheck"
for t in "$out"/gcc-double/tests/test_*; do
    valgrind --quiet --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=all \
        "$t" >/dev/null 2>"$out/memcheck.log" || { cat "$out/memcheck.log"; exit 1; }
    echo "memcheck clean: $(basename "$t")"
done

# Coverage of src/ by the whole suite (gcov + lcov), printed per file.
echo "== coverage"
CC=gcc CXX=g++ cmake -S "$root" -B "$out/coverage" -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_C_FLAGS="--coverage -O0" -DCMAKE_EXE_LINKER_FLAGS=--coverage \
    -DFLOWCAL_ORACLE=OFF >/dev/null
cmake --build "$out/coverage" -j "$jobs" >/dev/null
# (gcov adds its own counters in .bss: the symbol check does not apply here)
ctest --test-dir "$out/coverage" -j "$jobs" -E symbols >/dev/null
lcov --quiet --capture --directory "$out/coverage" --rc lcov_branch_coverage=1 \
    --output-file "$out/coverage/all.info"
lcov --quiet --extract "$out/coverage/all.info" "$root/src/*" --rc lcov_branch_coverage=1 \
    --output-file "$out/coverage/src.info"
lcov --list "$out/coverage/src.info" --rc lcov_branch_coverage=1 | sed -n '3,$p'

# The built-in example runs (the README's first command).
"$out/gcc-double/tools/flowcal" demo

# Install, then build the README's example against the package: find_package and
# pkg-config.
echo "== install + consumer"
prefix="$out/prefix"
cmake --install "$out/gcc-double" --prefix "$prefix" >/dev/null
awk '/<!-- example:begin -->/{f=1; next} /<!-- example:end -->/{f=0} f' README.md |
    sed '/^```/d' > "$out/example.c"
cmake -S "$root/tests/consumer" -B "$out/consumer" -DCMAKE_PREFIX_PATH="$prefix" \
    -DEXAMPLE_SOURCE="$out/example.c" >/dev/null
cmake --build "$out/consumer" >/dev/null
"$out/consumer/example"
PKG_CONFIG_PATH="$prefix/lib/pkgconfig" cc -std=c99 -Wall -Werror "$out/example.c" \
    $(PKG_CONFIG_PATH="$prefix/lib/pkgconfig" pkg-config --cflags --libs --static flowcal) \
    -o "$out/example-pc"
"$out/example-pc"

# The real-sequence regression (TUM fr1/desk in ../shared; skips when absent).
if command -v python3 >/dev/null 2>&1 && [ -f "$root/tools/flow/requirements.txt" ]; then
    echo "== real data (TUM fr1/desk)"
    python3 -m pip install -q -r "$root/tools/flow/requirements.txt"
    FLOWCAL_BIN="$out/gcc-double/tools/flowcal" python3 -m pytest "$root/tests/real" -q
fi

# Cortex-M under QEMU, when the port's script is present.
if [ -x "$root/ports/ci.sh" ]; then
    echo "== ports"
    "$root/ports/ci.sh"
fi
echo "== all checks passed"
