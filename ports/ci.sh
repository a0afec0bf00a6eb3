#!/bin/sh
# ports/ci.sh - flowcal's own tests on QEMU MPS2, end to end:
#   Cortex-M4F, FLOWCAL_REAL=float  on mps2-an386
#   Cortex-M7,  FLOWCAL_REAL=double on mps2-an500
# For each: configure ports/cortex-m (standalone CMake project) with its toolchain
# file, build (library with -Werror), run the CTest tests (test_stages, test_pipeline
# and stack_measure under QEMU; no_soft_double checks the library needs no
# __aeabi_d*), time them, and print a PASS/FAIL summary. Exit status 0 only if every
# step of every config passed.
#
#   ports/ci.sh                  # from anywhere in a clone
#   FLOWCAL_PORT_BUILD=/tmp/x ports/ci.sh    # build dirs /tmp/x-m4f, /tmp/x-m7
#   FLOWCAL_PORT_CONFIGS="m7" ports/ci.sh    # only one config (m4f, m7)
#   FLOWCAL_CI_NO_INSTALL=1 ports/ci.sh      # never call apt-get
#
# Build dirs default to <repo>/build-port-m4f and build-port-m7 (gitignored: build*/)
# and are recreated on every run. Missing tools (arm-none-eabi-gcc, newlib,
# qemu-system-arm, cmake) are installed with apt-get on Debian/Ubuntu.
set -u

here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/.." && pwd)
port="$here/cortex-m"
build_base=${FLOWCAL_PORT_BUILD:-$repo/build-port}
configs=${FLOWCAL_PORT_CONFIGS:-m4f m7}
jobs=$(nproc 2>/dev/null || echo 2)

say() { printf '%s\n' "ci.sh: $*"; }

# ---- tools -------------------------------------------------------------------------
have_newlib() {
    # newlib's headers and the hard-float Thumb multilib of libc_nano
    command -v arm-none-eabi-gcc >/dev/null 2>&1 || return 1
    f=$(arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard \
        -print-file-name=libc_nano.a 2>/dev/null)
    [ -f "$f" ]
}

need=""
command -v arm-none-eabi-gcc >/dev/null 2>&1 || need="$need gcc-arm-none-eabi"
have_newlib || need="$need libnewlib-arm-none-eabi"
command -v qemu-system-arm >/dev/null 2>&1 || need="$need qemu-system-arm"
command -v cmake >/dev/null 2>&1 || need="$need cmake"
command -v ctest >/dev/null 2>&1 || case $need in *cmake*) ;; *) need="$need cmake" ;; esac
if [ -n "$need" ]; then
    if [ -n "${FLOWCAL_CI_NO_INSTALL:-}" ]; then
        say "missing:$need (FLOWCAL_CI_NO_INSTALL is set)"
        exit 1
    fi
    if ! command -v apt-get >/dev/null 2>&1; then
        say "missing:$need and no apt-get; install them by hand"
        exit 1
    fi
    sudo=""
    if [ "$(id -u)" -ne 0 ]; then
        if command -v sudo >/dev/null 2>&1; then
            sudo="sudo"
        else
            say "missing:$need; need root or sudo for apt-get"
            exit 1
        fi
    fi
    say "installing:$need"
    # shellcheck disable=SC2086
    $sudo apt-get update && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y $need \
        || { say "apt-get install failed"; exit 1; }
fi
say "$(arm-none-eabi-gcc --version | head -n 1)"
say "$(qemu-system-arm --version | head -n 1)"
say "$(cmake --version | head -n 1)"

# ---- build and run -----------------------------------------------------------------
now() { date +%s.%N 2>/dev/null || date +%s; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }

summary=""
failed=0
for cfg in $configs; do
    case $cfg in
        m4f) toolchain=toolchain-cortex-m4f.cmake real=float board=mps2-an386 ;;
        m7) toolchain=toolchain-cortex-m7.cmake real=double board=mps2-an500 ;;
        *)
            say "unknown config '$cfg' (m4f, m7)"
            exit 2
            ;;
    esac
    dir="$build_base-$cfg"
    log="$dir/ci-build.log"
    say "=== $cfg: FLOWCAL_REAL=$real on $board, build dir $dir"
    rm -rf "$dir" && mkdir -p "$dir" || exit 1
    status=PASS
    what=""
    if ! cmake -S "$port" -B "$dir" --toolchain "$port/$toolchain" \
            -DFLOWCAL_REAL="$real" -DFLOWCAL_BOARD="$board" >"$log" 2>&1; then
        status=FAIL what="configure"
        cat "$log"
    elif ! cmake --build "$dir" -j "$jobs" >>"$log" 2>&1; then
        status=FAIL what="build"
        cat "$log"
    else
        for t in test_stages test_pipeline; do
            arm-none-eabi-size "$dir/$t.elf" | tail -n 1 | awk -v t="$t" \
                '{ printf "ci.sh: %s.elf: text %s data %s bss %s\n", t, $1, $2, $3 }'
        done
        t0=$(now)
        # -V: the tests' print_message lines (measured errors) are part of the record
        ctest --test-dir "$dir" -V --timeout 900
        rc=$?
        t1=$(now)
        secs=$(elapsed "$t0" "$t1")
        if [ $rc -ne 0 ]; then
            status=FAIL what="ctest rc $rc"
        fi
        what="${what:+$what, }ctest ${secs}s"
    fi
    [ $status = PASS ] || failed=1
    summary="$summary
$status  $cfg ($real, $board): $what"
done

echo
say "summary:$summary"
if [ $failed -ne 0 ]; then
    say "FAIL"
    exit 1
fi
say "PASS"
exit 0
