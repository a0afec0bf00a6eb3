#!/bin/sh
# SPDX-License-Identifier: BSD-3-Clause
# check.sh - install what the tests need (Debian), then build and test flowcal every
# way CI does: the README's first command as a new user meets it (no CMocka), gcc and
# clang, float and double, the sanitizers, the installed package and the README's
# example. This is the README's test command and what .ci/run runs.
#
# Every section prints its time ("-- NAME: N s") and the run ends with the list (also
# in $FLOWCAL_CHECK_DIR/times.txt). Environment:
#   FLOWCAL_CHECK_DIR      build directories (default build-check/ in the repository)
#   FLOWCAL_FUZZ_SECONDS   seconds per fuzz target (default 30)
#   FLOWCAL_TUM_DATA       the TUM fr1/desk frames (default ../shared/data/tum-fr1-desk
#                          beside the repository; absent: the real-data step says so)
set -eu
cd "$(dirname "$0")/.."
root=$(pwd)
out=${FLOWCAL_CHECK_DIR:-$root/build-check}
jobs=$(nproc 2>/dev/null || echo 2)
mkdir -p "$out"
: > "$out/times.txt"

# section NAME: ends the running section (prints and records its time), starts NAME.
# An empty NAME only ends the running one. The time is wall-clock seconds and the CPU
# seconds of the programs the section ran (user + system, from `times`): on a loaded
# machine the wall time grows, the CPU time much less.
cpu() { # (`times` in this shell: in a pipe or $(...) it would see a subshell's)
    times > "$out/.times"
    awk 'NR == 2 { split($1, u, "m"); split($2, s, "m");
                   printf "%d", u[1] * 60 + u[2] + s[1] * 60 + s[2] }' "$out/.times"
}
t_all=$(date +%s)
t_sec=$t_all
c_sec=0
sec=""
# On any exit the times so far are printed, and a failure names its section.
finish() {
    rc=$?
    failed_in=$sec
    section ""
    echo "== times"
    cat "$out/times.txt"
    cpu > "$out/.cpu"
    echo "total: $(( $(date +%s) - t_all )) s (CPU $(cat "$out/.cpu") s) on $jobs cores," \
        "load average $(cut -d ' ' -f 1-3 /proc/loadavg 2>/dev/null || echo unknown)"
    if [ "$rc" -eq 0 ]; then
        echo "== all checks passed"
    else
        echo "== FAILED (exit $rc) in: $failed_in"
    fi
}
trap finish EXIT
section() {
    t_now=$(date +%s)
    cpu > "$out/.cpu"
    c_now=$(cat "$out/.cpu")
    if [ -n "$sec" ]; then
        echo "-- $sec: $((t_now - t_sec)) s (CPU $((c_now - c_sec)) s)"
        printf '%6d s  CPU %6d s  %s\n' "$((t_now - t_sec))" "$((c_now - c_sec))" "$sec" \
            >> "$out/times.txt"
    fi
    sec=$1
    t_sec=$t_now
    c_sec=$c_now
    if [ -n "$sec" ]; then echo "== $sec"; fi
}

need=""
for pkg in cmake gcc g++ clang libcmocka-dev libeigen3-dev liblapacke-dev pkg-config lcov \
    valgrind python3 make gcc-arm-none-eabi libnewlib-arm-none-eabi; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need="$need $pkg"
done
# the Python package's build needs the headers and venv of the Python that runs it
if command -v python3 >/dev/null 2>&1 &&
    ! python3 -c 'import venv, ensurepip, sysconfig, os; assert os.path.exists(sysconfig.get_paths()["include"] + "/Python.h")' \
        >/dev/null 2>&1; then
    need="$need python3-dev python3-venv"
fi
if [ -n "$need" ]; then
    section "installing:$need"
    sudo_=""
    [ "$(id -u)" -eq 0 ] || sudo_=sudo
    $sudo_ apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo_ apt-get install -y -qq $need >/dev/null
fi

# ---- the README's first command, as a new user meets it ----------------------------
# CMocka hidden: CMAKE_DISABLE_FIND_PACKAGE_cmocka makes find_package(cmocka) fail, and
# the top-level CMakeLists.txt then skips its fallback search for the bare header and
# library too. Proved below: the skip message appears, no test is registered, no test
# program is built, and asking for the tests explicitly is an error.
section "first command without CMocka (top level and add_subdirectory)"
nocmocka=-DCMAKE_DISABLE_FIND_PACKAGE_cmocka=ON
rm -rf "$out/first"
cmake -S "$root" -B "$out/first" $nocmocka > "$out/first.log" 2>&1 ||
    { cat "$out/first.log"; exit 1; }
grep -- '-- flowcal: tests skipped, CMocka not found' "$out/first.log" ||
    { echo "FAIL: no skip message without CMocka"; cat "$out/first.log"; exit 1; }
cmake --build "$out/first" -j "$jobs" >/dev/null
ctest --test-dir "$out/first" -N | grep -q '^Total Tests: 0$' ||
    { echo "FAIL: tests registered without CMocka"; exit 1; }
if [ -e "$out/first/tests" ]; then echo "FAIL: tests/ configured without CMocka"; exit 1; fi
"$out/first/tools/flowcal" demo
for ask in -DBUILD_TESTING=ON -DFLOWCAL_BUILD_TESTS=ON; do
    rm -rf "$out/first-ask"
    if cmake -S "$root" -B "$out/first-ask" $nocmocka "$ask" > "$out/first-ask.log" 2>&1 ||
        ! grep -q 'but CMocka' "$out/first-ask.log"; then
        echo "FAIL: $ask without CMocka did not stop with the CMocka message"
        cat "$out/first-ask.log"
        exit 1
    fi
    echo "$ask without CMocka: configure error, as it should be"
done
rm -rf "$out/first-ask" "$out/first-ask.log"
# The README's example in a project that adds flowcal with add_subdirectory (as
# FetchContent does) and has tests of its own: flowcal adds none and looks for no CMocka.
awk '/<!-- example:begin -->/{f=1; next} /<!-- example:end -->/{f=0} f' README.md |
    sed '/^```/d' > "$out/example.c"
rm -rf "$out/subproject"
cmake -S "$root/tests/consumer" -B "$out/subproject" -DFLOWCAL_SOURCE_DIR="$root" \
    -DEXAMPLE_SOURCE="$out/example.c" $nocmocka > "$out/subproject.log" 2>&1 ||
    { cat "$out/subproject.log"; exit 1; }
cmake --build "$out/subproject" -j "$jobs" >/dev/null
ctest --test-dir "$out/subproject" -N | grep -q '^Total Tests: 1$' ||
    { echo "FAIL: a subproject flowcal added tests"; ctest --test-dir "$out/subproject" -N;
      exit 1; }
ctest --test-dir "$out/subproject" --output-on-failure -V > "$out/subproject.log" 2>&1 ||
    { cat "$out/subproject.log"; exit 1; }
grep -E '^1: (f|omega|v_dir) ' "$out/subproject.log"

# ---- the suite, per configuration --------------------------------------------------
# configure NAME CMAKE-ARGS...; then build_all NAME...: builds them all at once (the
# oracle's one C++ file compiles for minutes and would leave a core idle), then
# test_all NAME...: runs each one's tests.
configure() {
    name=$1
    shift
    rm -rf "${out:?}/$name" # never a build of an earlier run, another tree or another path
    cmake -S "$root" -B "$out/$name" -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" \
        > "$out/$name.configure.log" 2>&1 || { cat "$out/$name.configure.log"; exit 1; }
}
build_all() {
    pids=""
    for name in "$@"; do
        cmake --build "$out/$name" -j "$jobs" > "$out/$name.build.log" 2>&1 &
        pids="$pids $!"
    done
    bad=0
    for p in $pids; do wait "$p" || bad=1; done
    if [ $bad -ne 0 ]; then
        for name in "$@"; do tail -n 30 "$out/$name.build.log"; done
        exit 1
    fi
}
test_all() { # NAME... [-- CTEST-ARGS...]
    names=""
    while [ $# -gt 0 ] && [ "$1" != "--" ]; do names="$names $1"; shift; done
    [ $# -gt 0 ] && shift
    for name in $names; do
        echo "-- ctest $name"
        ctest --test-dir "$out/$name" --output-on-failure -j "$jobs" "$@"
    done
}

# gcc, both real types, with the Eigen oracle; the same with the LAPACKE eigen-solver
# backend (the whole suite again, oracle included). The oracle (the only C++) is built
# without debug information: its one file takes 3.5 CPU minutes to compile with -g and
# 2.7 without, and it prints the worst seed of any failure to debug from.
section "gcc double + float, gcc + LAPACKE double + float (with the oracle)"
nog="-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -DNDEBUG"
for real in double float; do
    CC=gcc CXX=g++ configure "gcc-$real" -DFLOWCAL_REAL=$real "$nog"
    CC=gcc CXX=g++ configure "lapacke-$real" -DFLOWCAL_REAL=$real "$nog" \
        -DFLOWCAL_EIGENSOLVER=lapacke
done
build_all gcc-double gcc-float lapacke-double lapacke-float
test_all gcc-double gcc-float lapacke-double lapacke-float

# The configurations of configs/ (flowcal_config.h's FLOWCAL_WITH_*: features left
# out), gcc, both real types: the library and the tests that apply (test_config checks
# what each keeps and refuses, test_egomotion the ego-motion every one has; the symbol
# test). About 30 s of CPU for all of them.
section "configurations (configs/): gcc double + float"
cfgs=""
for f in "$root"/configs/flowcal_*.h; do
    c=$(basename "$f" .h)
    for real in double float; do
        CC=gcc configure "$c-$real" -DFLOWCAL_REAL=$real -DFLOWCAL_ORACLE=OFF \
            -DFLOWCAL_CONFIG_FILE="$f"
        cfgs="$cfgs $c-$real"
    done
done
build_all $cfgs
test_all $cfgs

# clang, both real types, under AddressSanitizer + UndefinedBehaviorSanitizer (no
# recovery): one build gives clang's warnings and code and the sanitizers (a plain clang
# build and a gcc sanitizer build were each a full suite more, for nothing that these
# do not catch). No oracle: it checks the kernels' arithmetic, which the gcc builds
# above cover, and it is the slowest thing to compile.
# The instrumented library has the sanitizers' own writable data and references, so the
# symbol test runs there on a plain clang build of the library alone.
section "clang + ASan/UBSan double + float"
san="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
for real in double float; do
    CC=clang CXX=clang++ configure "clang-asan-$real" -DFLOWCAL_REAL=$real \
        -DFLOWCAL_ORACLE=OFF -DCMAKE_C_FLAGS="$san" -DCMAKE_EXE_LINKER_FLAGS="$san"
    CC=clang configure "clang-lib-$real" -DFLOWCAL_REAL=$real -DBUILD_TESTING=OFF \
        -DFLOWCAL_BUILD_TOOLS=OFF
done
build_all clang-asan-double clang-asan-float clang-lib-double clang-lib-float
test_all clang-asan-double clang-asan-float -- -E '^symbols$'
for real in double float; do
    echo "-- symbols, clang $real"
    sh "$root/tests/check_symbols.sh" nm "$out/clang-lib-$real/libflowcal-$real.a"
done

# The Eigen oracle's per-kernel lines, from the runs above (ctest keeps their output).
section "oracle figures"
for cfg in gcc-double gcc-float lapacke-double lapacke-float; do
    echo "-- oracle ($cfg)"
    grep -E '^oracle [a-z0-9_]+: |^[0-9]+ passed, [0-9]+ failed in ' \
        "$out/$cfg/Testing/Temporary/LastTest.log" || {
        echo "FAIL: no oracle output in $cfg"
        exit 1
    }
done

# Static analysis (cppcheck with the MISRA addon as information, clang-tidy, exported
# symbols) and a bounded fuzz run of every target.
section "static analysis"
FLOWCAL_SA_DIR="$out/sa" sh "$root/tools/ci/static_analysis.sh"
sh "$root/tools/ci/spdx.sh" && echo "spdx: every tracked source, script and build file has its line"
section "fuzz"
FUZZ_BUILD="$out/fuzz" sh "$root/tools/ci/fuzz.sh" "${FLOWCAL_FUZZ_SECONDS:-30}"

# valgrind memcheck over the unit tests (gcc, double), $jobs at a time, the three
# longest first (166, 136 and 106 s under memcheck): it finds reads of uninitialised memory, which the sanitizers above do not.
# Not test_accuracy: it repeats the same code over hundreds of scenes for its
# statistics, and without it the rest of the suite covers the same lines of src/ (96.4%)
# and all but one of its branches (measured with gcov at 6aa8770), while under memcheck
# it was the longest part of the whole check (727 s at a load of 3-4).
section "valgrind memcheck"
mkdir -p "$out/memcheck"
{
    for t in test_refine test_rolling_shutter test_stream; do
        echo "$out/gcc-double/tests/$t"
    done
    ls "$out"/gcc-double/tests/test_* | grep -v -e '/test_refine$' -e '/test_accuracy$' \
        -e '/test_rolling_shutter$' -e '/test_stream$' -e '\.[^/]*$'
} | logs="$out/memcheck" xargs -P "$jobs" -n 1 sh -c '
    t0=$(date +%s)
    log="$logs/$(basename "$0").log"
    if valgrind --quiet --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=all \
            "$0" >/dev/null 2>"$log"; then
        echo "memcheck clean: $(basename "$0") ($(( $(date +%s) - t0 )) s)"
    else
        cat "$log"
        echo "memcheck FAILED: $(basename "$0")"
        exit 255
    fi'

# Coverage of src/ by the whole suite (gcov + lcov), printed per file.
section "coverage"
rm -rf "$out/coverage" # counts of an earlier run would add up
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

# Install, then build the README's example against the package, both kinds: the
# static library of the gcc double builds above (Jacobi and LAPACKE), and a shared one
# (BUILD_SHARED_LIBS, the library and the program only); each through find_package and
# through `pkg-config --cflags --libs` as the README gives it (and --static for the
# static one). The shared programs must load the installed soname, and the library
# must export exactly the functions of flowcal.h.
section "install + consumer (static and shared: find_package, pkg-config)"
ran() { # WHAT PROGRAM...: runs it (its failure stops the check), prints its first line
    what=$1
    shift
    "$@" > "$out/ran.txt"
    echo "-- $what: $(head -n 1 "$out/ran.txt")"
}
consume() { # PREFIX NAME: the README's example through find_package and pkg-config
    rm -rf "${out:?}/$2"
    cmake -S "$root/tests/consumer" -B "$out/$2" -DCMAKE_PREFIX_PATH="$1" \
        -DEXAMPLE_SOURCE="$out/example.c" >/dev/null
    cmake --build "$out/$2" >/dev/null
    ran "$2, find_package" "$out/$2/example"
    pc="$1/lib/pkgconfig"
    echo "-- $2: pkg-config --libs flowcal = $(PKG_CONFIG_PATH="$pc" pkg-config --libs flowcal |
        sed "s|$out/||g")"
    # shellcheck disable=SC2046 # the flags are words
    cc -std=c99 -Wall -Werror "$out/example.c" \
        $(PKG_CONFIG_PATH="$pc" pkg-config --cflags --libs flowcal) -o "$out/$2-pc"
    LD_LIBRARY_PATH="$1/lib" ran "$2, pkg-config" "$out/$2-pc"
}
for cfg in gcc-double lapacke-double; do
    prefix="$out/prefix-$cfg"
    rm -rf "$prefix"
    cmake --install "$out/$cfg" --prefix "$prefix" >/dev/null
    consume "$prefix" "consumer-$cfg"
    # shellcheck disable=SC2046 # the flags are words
    cc -std=c99 -Wall -Werror "$out/example.c" \
        $(PKG_CONFIG_PATH="$prefix/lib/pkgconfig" pkg-config --cflags --libs --static flowcal) \
        -o "$out/consumer-$cfg-pc-static"
    ran "consumer-$cfg, pkg-config --static" "$out/consumer-$cfg-pc-static"
done
configure shared -DBUILD_SHARED_LIBS=ON -DBUILD_TESTING=OFF
cmake --build "$out/shared" -j "$jobs" >/dev/null
prefix="$out/prefix-shared"
rm -rf "$prefix"
cmake --install "$out/shared" --prefix "$prefix" >/dev/null
if ls "$prefix"/lib/*.a >/dev/null 2>&1; then echo "FAIL: a static library installed"; exit 1; fi
consume "$prefix" consumer-shared
soname=libflowcal-double.so.$(awk '/^#define FLOWCAL_VERSION_MAJOR /{a=$3}
    /^#define FLOWCAL_VERSION_MINOR /{b=$3} END{print a "." b}' "$root/include/flowcal.h")
for exe in "$out/consumer-shared/example" "$out/consumer-shared-pc" "$prefix/bin/flowcal"; do
    readelf -d "$exe" | grep NEEDED | grep -qF "[$soname]" ||
        { echo "FAIL: $exe does not load $soname"; readelf -d "$exe"; exit 1; }
done
echo "the shared programs load $soname"
LD_LIBRARY_PATH="$prefix/lib" "$prefix/bin/flowcal" demo > "$out/ran.txt"
grep '^status: ok$' "$out/ran.txt"
sh "$root/tests/check_symbols.sh" nm "$prefix/lib/libflowcal-double.so" \
    "$prefix/include/flowcal.h" cc

# The drop-in pair (tools/amalgamate.py; README, "Drop into a firmware build"): the
# script's own tests on small trees made to hit each hazard it handles; then this
# tree's flowcal.c and flowcal.h, built with the strict flags by gcc and clang on the
# host and by arm-none-eabi-gcc for the Cortex-M4F (no software double in float), in
# float and double. Against each host build: the README's example and every test that
# needs only flowcal.h (test_accuracy and test_badinput among them), and the
# program built on it, which must print the library's answers byte for byte. The
# FLOWCAL_CONFIG_FILE hook must select the real type and the LAPACKE backend.
section "drop-in pair (tools/amalgamate.py: gcc, clang, arm-none-eabi-gcc)"
am="$out/amalgamation"
rm -rf "$am"
mkdir -p "$am"
python3 "$root/tools/test_amalgamate.py" 2> "$am/test.log" || { cat "$am/test.log"; exit 1; }
tail -n 1 "$am/test.log"
python3 "$root/tools/amalgamate.py" "$am/pair"
cmake --build "$out/gcc-double" --target amalgamation >/dev/null 2>&1
for f in flowcal.c flowcal.h; do cmp "$am/pair/$f" "$out/gcc-double/amalgamation/$f"; done
strict="-std=c99 -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Wdouble-promotion -Werror"
testflags="-std=c99 -O2 -Wall -Wextra -Wpedantic -Wshadow -Werror" # as tests/CMakeLists.txt
m4f="-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard" # ports/cortex-m
public=""
# the tests whose headers are all in tests/ and include nothing of src/ themselves
for t in "$root"/tests/test_*.c; do
    own=yes
    for h in $(sed -n 's/^#include "\([^"]*\)".*/\1/p' "$t"); do
        [ -f "$root/tests/$h" ] || own=no
        [ ! -f "$root/tests/$h" ] ||
            for g in $(sed -n 's/^#include "\([^"]*\)".*/\1/p' "$root/tests/$h"); do
                [ -f "$root/tests/$g" ] || [ "$g" = flowcal.h ] || own=no
            done
    done
    [ $own = no ] || public="$public $(basename "$t" .c)"
done
for t in test_accuracy test_badinput; do
    case " $public " in *" $t "*) ;; *) echo "FAIL: $t needs more than flowcal.h"; exit 1 ;; esac
done
for real in float double; do
    def="-DFLOWCAL_REAL_$(echo $real | tr a-z A-Z)=1"
    arm-none-eabi-gcc $strict -O2 $m4f $def -c "$am/pair/flowcal.c" -o "$am/m4f-$real.o"
    if [ $real = float ] && arm-none-eabi-nm "$am/m4f-$real.o" |
        grep -E '__aeabi_d|__aeabi_f2d|__aeabi_u?i2d|__aeabi_u?l2d|__[a-z]+df[0-9]'; then
        echo "FAIL: software double in the M4F float build of the drop-in"; exit 1
    fi
    echo "arm-none-eabi-gcc $real (M4F): strict build clean"
    for cc in gcc clang; do
        b="$am/$cc-$real"
        mkdir -p "$b"
        $cc $strict -O2 $def -c "$am/pair/flowcal.c" -o "$b/flowcal.o"
        $cc -std=c99 -Wall -Wextra -Wpedantic -Werror $def -I"$am/pair" "$out/example.c" \
            "$b/flowcal.o" -lm -o "$b/example"
        "$b/example" > "$b/example.txt"
        for f in scene truth crb track_scene; do
            $cc $testflags $def -I"$am/pair" -c "$root/tests/$f.c" -o "$b/$f.o"
        done
        for t in $public; do
            $cc $testflags $def -I"$am/pair" "$root/tests/$t.c" "$b/scene.o" "$b/truth.o" \
                "$b/crb.o" "$b/track_scene.o" "$b/flowcal.o" -lcmocka -lm -o "$b/$t"
            "$b/$t" > "$b/$t.log" 2>&1 || { cat "$b/$t.log"; echo "FAIL: $t, $cc $real"; exit 1; }
        done
        echo "$cc $real: strict build clean; the example and$public pass"
    done
    # the program on the drop-in against the program on the library (gcc, -O2 -g)
    b="$am/gcc-$real"
    gcc -std=c99 -O2 -g $def -I"$am/pair" -I"$root/tools" "$root"/tools/*.c \
        "$am/pair/flowcal.c" -lm -o "$b/flowcal"
    lib="$out/gcc-$real/tools/flowcal"
    "$b/flowcal" demo > "$b/demo.txt"
    "$lib" demo | cmp - "$b/demo.txt"
    for seed in 1 2 3; do
        "$lib" demo --seed $seed --csv "$b/d$seed.csv" >/dev/null || true # not all solve
        for opt in "" --fixed-focal "--focal 800" --no-robust; do
            # shellcheck disable=SC2086
            "$lib" solve --pp 330,250 $opt "$b/d$seed.csv" > "$b/lib.json" 2>/dev/null || true
            # shellcheck disable=SC2086
            "$b/flowcal" solve --pp 330,250 $opt "$b/d$seed.csv" 2>/dev/null | cmp - "$b/lib.json"
        done
    done
    echo "gcc $real: the program on the drop-in prints the library's answers"
done
# The README's Makefile snippet, as given, around the README's example and the pair
mkdir -p "$am/make/lib/flowcal"
cp "$am/pair/flowcal.c" "$am/pair/flowcal.h" "$am/make/lib/flowcal/"
cp "$out/example.c" "$am/make/main.c"
{
    awk '/^```make$/{f=1; next} /^```$/{f=0} f' "$root/README.md"
    printf 'example: main.o $(OBJS)\n\t$(CC) $(LDFLAGS) -o $@ main.o $(OBJS) $(LDLIBS)\n'
} > "$am/make/Makefile"
make -s -C "$am/make" example
"$am/make/example" > "$am/make/example.txt"
echo "the README's Makefile: $(head -n 1 "$am/make/example.txt")"
# FLOWCAL_CONFIG_FILE: a user's header chooses float; another the LAPACKE backend
mkdir -p "$am/cfg"
echo '#define FLOWCAL_REAL_FLOAT 1' > "$am/cfg/real_float.h"
echo "#define FLOWCAL_USE_LAPACKE 1" > "$am/cfg/use_lapacke.h"
printf '#include <stdio.h>\n#include "flowcal.h"\nint main(void) { printf("%%s %%u %%u\\n", FLOWCAL_REAL_NAME, (unsigned)sizeof(flowcal_real), (unsigned)FLOWCAL_EIGEN_WORKSPACE); return 0; }\n' \
    > "$am/cfg/probe.c"
for cfg in real_float use_lapacke; do
    hook="-DFLOWCAL_CONFIG_FILE=\"$cfg.h\""
    extra=""
    [ $cfg = use_lapacke ] && extra=-llapacke
    gcc $strict -O2 "$hook" -I"$am/cfg" -I"$am/pair" -c "$am/pair/flowcal.c" -o "$am/cfg/$cfg.o"
    gcc -std=c99 -Wall -Werror "$hook" -I"$am/cfg" -I"$am/pair" "$am/cfg/probe.c" -o "$am/cfg/$cfg"
    gcc -std=c99 -Wall -Werror "$hook" -I"$am/cfg" -I"$am/pair" "$out/example.c" \
        "$am/cfg/$cfg.o" $extra -lm -o "$am/cfg/$cfg-example"
    "$am/cfg/$cfg-example" > "$am/cfg/$cfg-example.txt"
    "$am/cfg/$cfg" > "$am/cfg/$cfg.txt"
    echo "FLOWCAL_CONFIG_FILE=$cfg.h: real type, its size, eigen workspace: $(cat "$am/cfg/$cfg.txt")"
done
grep -q '^float 4 0$' "$am/cfg/real_float.txt" || { echo "FAIL: no float"; exit 1; }
grep -q "^double 8 [1-9]" "$am/cfg/use_lapacke.txt" || { echo "FAIL: no LAPACKE"; exit 1; }

# FOOTPRINT.md's claim about a user's firmware build: the top-level project with the M4F
# toolchain file and MinSizeRel builds the objects it measures, byte for byte.
section "MinSizeRel = FOOTPRINT.md (tools/ci/minsizerel.sh)"
FLOWCAL_MSR_BUILD="$out/msr" sh "$root/tools/ci/minsizerel.sh"

# The Python package (tools/python) as users get it: an sdist, a wheel built from the
# sdist alone, the wheel installed into a fresh venv with its test and video extras, its
# pytest suite and mypy --strict there (test.sh). The tools that call it run in the same
# venv (its Python is $py): the checks of tools/peers/peers.py and tools/flow (no circle
# of imports in tools/; the realbench code that needs no PoseLib), and the real-data
# step below.
py=""
if command -v python3 >/dev/null 2>&1; then
    section "python package (tools/python)"
    FLOWCAL_CHECK_DIR="$out" sh "$root/tools/python/test.sh"
    if [ -n "${FLOWCAL_PY:-}" ]; then   # the interpreter test.sh used
        py=$FLOWCAL_PY
        [ ! -d "$py" ] || py=$py/bin/python
    else
        py=$out/python-venv/bin/python
    fi
    "$py" -m pytest -q -p no:cacheprovider "$root/tools/peers/test_peers.py" \
        "$root/tools/flow/test_realbench.py"
fi

# The real-sequence regression (TUM fr1/desk; tests/real/test_tum.py finds the frames
# at $FLOWCAL_TUM_DATA, default ../shared/data/tum-fr1-desk beside the repository, and
# skips the whole module without them, which pytest reports as exit 5). Without the
# data this step says so in one line; with them it runs the test (OpenCV and the flowcal
# package in the venv above), and also checks the first case by pointing the test at an
# empty folder.
section "real data (TUM fr1/desk)"
tum=${FLOWCAL_TUM_DATA:-$root/../shared/data/tum-fr1-desk}
real_absent() { # DIR: the test must skip cleanly, with its reason, when DIR has no data
    rc=0
    FLOWCAL_TUM_DATA="$1" "$py" -m pytest "$root/tests/real" -q -rs -p no:cacheprovider \
        > "$out/real-absent.log" 2>&1 || rc=$?
    line=$(sed -n 's/^SKIPPED \[[0-9]*\] [^ ]* //p' "$out/real-absent.log")
    if [ $rc -ne 5 ] || ! echo "$line" | grep -q '^TUM data not present'; then
        echo "FAIL: tests/real without data: exit $rc, expected 5 with a skip"
        cat "$out/real-absent.log"
        exit 1
    fi
    echo "real data: skipped, $line"
}
if [ -z "$py" ]; then
    echo "real data: skipped, no python3"
elif [ -f "$tum/groundtruth.txt" ]; then
    "$py" -m pip install -q --disable-pip-version-check -r "$root/tools/flow/requirements.txt"
    "$py" -c 'import cv2, flowcal'   # fails here rather than skip in the test
    FLOWCAL_TUM_DATA="$tum" "$py" -m pytest "$root/tests/real" -q -p no:cacheprovider
    mkdir -p "$out/no-data"
    real_absent "$out/no-data"
else
    real_absent "$tum"
fi

# Firmware flags and FPU modes (issue 16): -ffast-math with gcc and clang, both real
# types; flush-to-zero on the host (MXCSR FTZ/DAZ) and on the boards (FPSCR.FZ/DN).
section "fast-math (gcc, clang; -O2 -ffast-math)"
FASTMATH_BUILD="$out/fastmath" sh "$root/tools/ci/fastmath.sh"
section "flush-to-zero (host MXCSR FTZ/DAZ, QEMU FPSCR.FZ/DN)"
FTZ_BUILD="$out/ftz" sh "$root/tools/ci/ftz.sh"

# Cortex-M and RISC-V under QEMU; then the boards
# built with clang (--target=thumbv7em-none-eabihf): the M4F tests at -O2, -Os, -O3,
# the M7 at -O2, and the answers of boards built at -Os/-O2/-O3 against the host.
section "ports (QEMU)"
FLOWCAL_PORT_BUILD="$out/port" sh "$root/ports/ci.sh"
section "ports: clang bare metal (QEMU)"
FLOWCAL_PORT_BUILD="$out/port" \
    FLOWCAL_PORT_CONFIGS="m4f-clang m4f-clang-Os m4f-clang-O3 m7-clang compare-clang" \
    sh "$root/ports/ci.sh"
