#!/bin/sh
# SPDX-License-Identifier: BSD-3-Clause
# tools/ci/minsizerel.sh - checks what FOOTPRINT.md says of a user's build: the top-level
# project configured with ports/cortex-m/toolchain-cortex-m4f.cmake and
# CMAKE_BUILD_TYPE=MinSizeRel (with and without -DFLOWCAL_CONFIG_FILE) builds the
# library objects tools/ci/footprint.sh measures (ports/cortex-m, -Os), byte for byte.
#
#   sh tools/ci/minsizerel.sh            # build dirs under ${FLOWCAL_MSR_BUILD:-/tmp/flowcal-msr}
# Needs cmake and arm-none-eabi-gcc/binutils. Exit status 0 only if every object matches.
set -u

here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
tc="$repo/ports/cortex-m/toolchain-cortex-m4f.cmake"
base=${FLOWCAL_MSR_BUILD:-/tmp/flowcal-msr}
fail=0

for t in cmake arm-none-eabi-gcc arm-none-eabi-ar; do
    command -v $t >/dev/null 2>&1 || { echo "minsizerel.sh: $t not found" >&2; exit 1; }
done

for cfg in "" egomotion; do
    features=""
    [ -n "$cfg" ] && features="-DFLOWCAL_CONFIG_FILE=$repo/configs/flowcal_$cfg.h"
    user="$base-user$cfg" port="$base-port$cfg"
    rm -rf "$user" "$port" "$user.x" "$port.x"
    # the user's build, as README and FOOTPRINT.md give it
    cmake -S "$repo" -B "$user" --toolchain "$tc" -DCMAKE_BUILD_TYPE=MinSizeRel $features \
        >"$user.log" 2>&1 && cmake --build "$user" --target flowcal >>"$user.log" 2>&1 ||
        { cat "$user.log" >&2; echo "minsizerel.sh: the user's build failed" >&2; exit 1; }
    # footprint.sh's m4f-Os objects (its build type has no flags of its own)
    cmake -S "$repo/ports/cortex-m" -B "$port" --toolchain "$tc" -DFLOWCAL_REAL=float \
        -DCMAKE_BUILD_TYPE=Footprint "-DFLOWCAL_PORT_EXTRA_C_FLAGS=-Os" $features \
        >"$port.log" 2>&1 && cmake --build "$port" --target flowcal >>"$port.log" 2>&1 ||
        { cat "$port.log" >&2; echo "minsizerel.sh: the footprint build failed" >&2; exit 1; }
    mkdir -p "$user.x" "$port.x"
    (cd "$user.x" && arm-none-eabi-ar x "$(find "$user" -name 'libflowcal*.a' | head -n 1)")
    (cd "$port.x" && arm-none-eabi-ar x "$(find "$port" -name 'libflowcal*.a' | head -n 1)")
    n=0
    for o in "$port.x"/*.obj; do
        n=$((n + 1))
        if ! cmp -s "$o" "$user.x/$(basename "$o")"; then
            echo "minsizerel.sh: ${cfg:-full}: $(basename "$o") differs" >&2
            fail=1
        fi
    done
    [ "$n" -gt 0 ] || { echo "minsizerel.sh: no objects" >&2; exit 1; }
    [ $fail -eq 0 ] && echo "minsizerel: ${cfg:-full} configuration: $n objects, MinSizeRel = FOOTPRINT.md's m4f-Os${cfg:++$cfg}, byte for byte"
done
exit $fail
