#!/bin/sh
# SPDX-License-Identifier: BSD-3-Clause
# tools/ci/footprint.sh - flowcal's code size and stack on Cortex-M, as markdown on stdout
# (FOOTPRINT.md style). Builds the library alone with ports/cortex-m (no tests) for
#   m4f-Os   Cortex-M4F, FLOWCAL_REAL=float,  -Os
#   m4f-O2   Cortex-M4F, FLOWCAL_REAL=float,  -O2
#   m7-O2    Cortex-M7,  FLOWCAL_REAL=double, -O2
#   CFG+NAME one of those with the configuration configs/flowcal_NAME.h (the features
#            flowcal_config.h lets a build leave out), e.g. m4f-Os+egomotion
# and reports, for each:
#   - .text/.rodata/.data/.bss per object of the library (arm-none-eabi-size -A,
#     summed over -ffunction-sections/-fdata-sections input sections) and the total;
#   - what a firmware actually links (solve_probe.elf: flowcal_solve() + libm + libc,
#     --gc-sections), split by archive, from the link map;
#   - the worst-case stack of flowcal_solve(): frames from -fstack-usage (.su) for
#     flowcal's functions and from the prologue (push/vpush/sub sp) for libm/libc,
#     calls from the disassembly of solve_probe.elf (so after inlining), longest path.
#     Indirect calls and recursion are reported; tail calls count as calls (upper
#     bound). With qemu-system-arm, also the stack measured on the board
#     (ports/cortex-m/stack_measure.c), a lower bound.
#
#   tools/ci/footprint.sh > FOOTPRINT.md
#   FLOWCAL_FP_CONFIGS="m7-O2" FLOWCAL_FP_BUILD=/tmp/fp tools/ci/footprint.sh
# Needs arm-none-eabi-gcc/binutils, libnewlib-arm-none-eabi, cmake; qemu-system-arm
# is optional (see ports/ci.sh, which installs them).
# Build dirs: $FLOWCAL_FP_BUILD-<config> (default <repo>/build-port-fp-<config>).
set -u

here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
port="$repo/ports/cortex-m"
base=${FLOWCAL_FP_BUILD:-$repo/build-port-fp}
configs=${FLOWCAL_FP_CONFIGS:-m4f-Os m4f-O2 m7-O2 m4f-Os+no_zoom m4f-Os+egomotion m4f-Os+egomotion_min}
root=${FLOWCAL_FP_ENTRY:-flowcal_solve}

die() {
    echo "footprint.sh: $*" >&2
    exit 1
}

for t in cmake arm-none-eabi-gcc arm-none-eabi-size arm-none-eabi-objdump; do
    command -v $t >/dev/null 2>&1 || die "$t not found"
done

build() { # build CONFIG -> prints the build dir
    cfg=$1
    case $cfg in
        m4f-*) tc=toolchain-cortex-m4f.cmake real=float ;;
        m7-*) tc=toolchain-cortex-m7.cmake real=double ;;
        *) die "unknown config $cfg" ;;
    esac
    opt=-${cfg#*-}
    opt=${opt%%+*}
    features=""
    case $cfg in
        *+*) features="-DFLOWCAL_CONFIG_FILE=$repo/configs/flowcal_${cfg#*+}.h" ;;
    esac
    dir="$base-$cfg"
    rm -rf "$dir"
    # Build type "Footprint" has no flags of its own: the optimisation level is the
    # one given here, and no -g/-DNDEBUG differences creep in.
    cmake -S "$port" -B "$dir" --toolchain "$port/$tc" -DFLOWCAL_REAL=$real \
        -DCMAKE_BUILD_TYPE=Footprint $features \
        "-DFLOWCAL_PORT_EXTRA_C_FLAGS=$opt -fstack-usage -fcallgraph-info=su" \
        >"$base-$cfg.log" 2>&1 &&
        cmake --build "$dir" --target flowcal_solve_probe_elf stack_measure \
            >>"$base-$cfg.log" 2>&1 ||
        { cat "$base-$cfg.log" >&2; die "build of $cfg failed"; }
    rm -f "$base-$cfg.log"
}

# size -A of each object -> markdown table rows + total
object_sizes() { # dir
    objs=$(find "$1/CMakeFiles/flowcal.dir" -name '*.c.obj' | sort)
    echo "| object | .text | .rodata | .data | .bss | total |"
    echo "|--------|------:|--------:|------:|-----:|------:|"
    for o in $objs; do
        arm-none-eabi-size -A "$o" | awk -v name="$(basename "$o" .obj)" '
            $1 ~ /^\.text/ { t += $2 } $1 ~ /^\.rodata/ { r += $2 }
            $1 ~ /^\.data/ { d += $2 } $1 ~ /^\.bss/ || $1 == "COMMON" { b += $2 }
            END { printf "| %s | %d | %d | %d | %d | %d |\n", name, t, r, d, b, t + r + d + b }'
    done | awk -F'|' '{ print; t += $3; r += $4; d += $5; b += $6 }
        END { printf "| **total** | **%d** | **%d** | **%d** | **%d** | **%d** |\n",
              t, r, d, b, t + r + d + b }'
}

# The link map of solve_probe.elf: bytes per archive and section class.
linked_sizes() { # map
    awk '
        /^Linker script and memory map/ { on = 1; next }
        !on { next }
        /^\/DISCARD\// { on = 0 }
        /^\.[A-Za-z_]/ { pending = "" }   # an output section header
        # input section, on one line or wrapped after a long name
        /^ \.[^ ]+$/ { pending = $1; next }
        /^ \.[^ ]+ +0x/ { sec = $1; addr = $2; size = $3; file = $4; emit(); pending = ""; next }
        /^ +0x[0-9a-f]+ +0x[0-9a-f]+ / && pending != "" {
            sec = pending; addr = $1; size = $2; file = $3; emit(); pending = ""; next }
        function hex(s,   i, n, c) {
            n = 0; s = tolower(s); sub(/^0x/, "", s)
            for (i = 1; i <= length(s); i++) n = 16 * n + index("0123456789abcdef", substr(s, i, 1)) - 1
            return n
        }
        function emit(   c, who, n) {
            n = hex(size); if (n == 0) return
            if (sec ~ /^\.text/ || sec ~ /^\.glue/ || sec ~ /^\.vfp11/ || sec ~ /^\.v4_bx/ || sec ~ /^\.iplt/) c = "text"
            else if (sec ~ /^\.rodata/ || sec ~ /^\.ARM\.ex/) c = "rodata"
            else if (sec ~ /^\.data/) c = "data"
            else if (sec ~ /^\.bss/ || sec == "COMMON") c = "bss"
            else return
            who = file
            if (who ~ /libflowcal/) who = "libflowcal"
            else if (who ~ /libm\.a/) who = "libm (newlib)"
            else if (who ~ /libc_nano\.a|libc\.a/) who = "libc (newlib-nano)"
            else if (who ~ /libgcc\.a/) who = "libgcc"
            else if (who ~ /solve_probe/) who = "probe (caller)"
            else who = "other (crt, linker)"
            sz[who, c] += n; whos[who] = 1
        }
        END {
            print "| from | .text | .rodata | .data | .bss | total |"
            print "|------|------:|--------:|------:|-----:|------:|"
            order = "libflowcal|libm (newlib)|libc (newlib-nano)|libgcc|probe (caller)|other (crt, linker)"
            k = split(order, w, "|")
            for (i = 1; i <= k; i++) {
                if (!(w[i] in whos)) continue
                t = sz[w[i], "text"]; r = sz[w[i], "rodata"]; d = sz[w[i], "data"]; b = sz[w[i], "bss"]
                printf "| %s | %d | %d | %d | %d | %d |\n", w[i], t, r, d, b, t + r + d + b
                T += t; R += r; D += d; B += b
            }
            printf "| **total** | **%d** | **%d** | **%d** | **%d** | **%d** |\n", T, R, D, B, T + R + D + B
        }' "$1"
}

# Worst-case stack from ROOT: .su frames (flowcal) + prologue frames (others), calls
# from the disassembly. Prints a per-function table and the worst chain.
stack_report() { # dir root
    dir=$1
    sufiles=$(find "$dir/CMakeFiles/flowcal.dir" -name '*.su' | sort)
    # su: "path:line:col:name<TAB>bytes<TAB>kind"
    cat $sufiles | awk -F'\t' '{ n = split($1, p, ":"); print p[n] "\t" $2 "\t" $3 }' \
        >"$dir/stack.su.tsv"
    arm-none-eabi-objdump -d --no-show-raw-insn "$dir/solve_probe.elf" >"$dir/solve_probe.dis"
    awk -F'\t' -v root="$2" -v sufile="$dir/stack.su.tsv" '
        BEGIN {
            while ((getline line < sufile) > 0) {
                split(line, f, "\t")
                if (f[1] in su) dup[f[1]] = 1   # two static functions of one name
                if (!(f[1] in su) || f[2] + 0 > su[f[1]]) su[f[1]] = f[2] + 0
                kind[f[1]] = f[3]
            }
        }
        function reglist(s,   n, i, e, a, b, c, r) {  # "{r4, r5, lr}" / "{d8-d10}"
            gsub(/[{} ]/, "", s); n = split(s, e, ","); c = 0
            for (i = 1; i <= n; i++) {
                if (split(e[i], r, "-") == 2) {
                    a = r[1]; b = r[2]; sub(/^[a-z]+/, "", a); sub(/^[a-z]+/, "", b)
                    c += b - a + 1
                } else c++
            }
            return c
        }
        /^[0-9a-f]+ <[^>]+>:$/ {
            fn = $0; sub(/^[0-9a-f]+ </, "", fn); sub(/>:$/, "", fn)
            addr = $0; sub(/ .*/, "", addr); sub(/^0+/, "", addr)
            id = addr; name[id] = fn; pro[id] = 0; dep[id] = 0
            if (fn in byname) byname[fn] = ""; else byname[fn] = id
            next
        }
        /^ +[0-9a-f]+:\t/ {
            op = $2; args = $3
            # frame = the deepest SP over a linear scan of the function: pushes and
            # `sub sp` add, pops and `add sp` subtract (clamped at 0, since several
            # exit blocks each pop the one frame). Handles shrink-wrapped code, which
            # tests and returns before its push.
            if (op == "push" || op == "push.w") dep[id] += 4 * reglist(args)
            else if (op ~ /^stmdb/ && args ~ /^sp!/) { a = args; sub(/^sp!, */, "", a); dep[id] += 4 * reglist(a) }
            else if (op ~ /^vpush/) dep[id] += (args ~ /d[0-9]/ ? 8 : 4) * reglist(args)
            else if (op ~ /^sub(\.w|w)?$/ && args ~ /^sp, /) { a = args; sub(/.*#/, "", a); sub(/[^0-9].*/, "", a); dep[id] += a + 0 }
            else if (op == "pop" || op == "pop.w") dep[id] -= 4 * reglist(args)
            else if (op ~ /^ldm/ && args ~ /^sp!/) { a = args; sub(/^sp!, */, "", a); dep[id] -= 4 * reglist(a) }
            else if (op ~ /^vpop/) dep[id] -= (args ~ /d[0-9]/ ? 8 : 4) * reglist(args)
            else if (op ~ /^add(\.w|w)?$/ && args ~ /^sp, /) { a = args; sub(/.*#/, "", a); sub(/[^0-9].*/, "", a); dep[id] -= a + 0 }
            else if (op ~ /^ldr/ && args ~ /^pc, \[sp\], #/) { a = args; sub(/.*#/, "", a); dep[id] -= a + 0 }
            if (dep[id] < 0) dep[id] = 0
            if (dep[id] > pro[id]) pro[id] = dep[id]
            if (op ~ /^blx/ && args ~ /^r|^ip|^lr|^sl|^fp/) indirect[id] = 1
            if (op ~ /^(bl|b|b\.w|b\.n)$/ && args ~ /^[0-9a-f]+ <[^>+]+>$/) {
                t = args; sub(/ .*/, "", t); tn = args; sub(/.*</, "", tn); sub(/>.*/, "", tn)
                if (tn != fn) { ne[id]++; callee[id, ne[id]] = t; tail[id, ne[id]] = (op != "bl") }
            }
        }
        function frame(id,   n) {
            n = name[id]
            if (!(n in su) && n ~ /\.[0-9]+$/) { sub(/\.[0-9]+$/, "", n) }  # foo.isra.0 -> foo.isra (.su)
            if ((n in su) && !(n in dup)) { src[id] = ".su " kind[n]; return su[n] }
            if (n in dup) { src[id] = "prologue (name not unique in .su)"; return pro[id] }
            src[id] = "prologue"; return pro[id]
        }
        function worst(id,   i, best, c, w) {
            if (id in memo) return memo[id]
            if (onstack[id]) { recursion = recursion " " name[id]; return 0 }
            onstack[id] = 1; best = 0; nxt[id] = ""
            for (i = 1; i <= ne[id]; i++) {
                c = callee[id, i]
                if (!(c in name)) continue
                w = worst(c)
                if (w > best) { best = w; nxt[id] = c }
            }
            if (indirect[id]) indirects = indirects " " name[id]
            onstack[id] = 0
            fr[id] = frame(id)
            memo[id] = fr[id] + best
            return memo[id]
        }
        END {
            r = byname[root]
            if (r == "") { print "(" root " not found in solve_probe.elf)"; exit 1 }
            total = worst(r)
            printf "Worst-case stack of `%s`: **%d bytes**", root, total
            printf " (the call itself; the caller adds its own frame).\n\n"
            print "Worst chain (frame = bytes pushed + `sub sp`; cumulative from the top):\n"
            print "| depth | function | frame | source | cumulative |"
            print "|------:|----------|------:|--------|-----------:|"
            id = r; d = 0; cum = 0
            while (id != "") {
                cum += fr[id]
                printf "| %d | `%s` | %d | %s | %d |\n", d++, name[id], fr[id], src[id], cum
                id = nxt[id]
            }
            print ""
            if (recursion != "") print "**Recursion** (cycle not counted) at:" recursion "\n"
            if (indirects != "") print "**Indirect calls** (not followed) in:" indirects "\n"
            if (recursion == "" && indirects == "")
                print "No recursion and no indirect calls under `" root "`: the bound is complete.\n"
            print "Frames of every function reachable from `" root "` (`.su` = gcc -fstack-usage;"
            print "`prologue` = deepest SP in the disassembly; both shown where both exist),"
            print "largest first:\n"
            for (k in memo) rows[++m] = k
            for (i = 1; i <= m; i++) for (j = i + 1; j <= m; j++)
                if (fr[rows[j]] > fr[rows[i]] || (fr[rows[j]] == fr[rows[i]] && name[rows[j]] < name[rows[i]])) {
                    t = rows[i]; rows[i] = rows[j]; rows[j] = t }
            agree = 0; both = 0
            for (i = 1; i <= m; i++) {
                k = rows[i]; n = name[k]
                if (!(n in su) && n ~ /\.[0-9]+$/) sub(/\.[0-9]+$/, "", n)
                if ((n in su) && !(n in dup)) { both++; if (su[n] == pro[k]) agree++ }
            }
            print "Check of the prologue parser (used for libm/libc): it agrees with `.su` on " agree " of " both " flowcal functions.\n"
            print "| function | frame | .su | prologue | worst from here |"
            print "|----------|------:|----:|---------:|----------------:|"
            for (i = 1; i <= m; i++) {
                k = rows[i]; n = name[k]
                if (!(n in su) && n ~ /\.[0-9]+$/) sub(/\.[0-9]+$/, "", n)
                s = (n in su) ? su[n] ((n in dup) ? "?" : "") : "-"
                printf "| `%s` | %d | %s | %d | %d |\n", n, fr[k], s, pro[k], memo[k]
            }
        }' "$dir/solve_probe.dis"
}

echo "# flowcal footprint on Cortex-M"
echo
echo "Generated by \`tools/ci/footprint.sh\` on $(date -u +%Y-%m-%d) from"
# the commit, "-dirty" when the library's or the port's sources differ from it (not the
# tree: this page itself is being written into it)
echo "\`$(cd "$repo" && { git rev-parse --short HEAD 2>/dev/null || echo unknown; } | tr -d '\n'
    git diff --quiet HEAD -- src include ports 2>/dev/null || printf -- '-dirty')\`,"
echo "$(arm-none-eabi-gcc --version | head -n 1), newlib-nano."
echo "Library flags: the toolchain file's CPU flags, \`-ffunction-sections -fdata-sections"
echo "-std=c99\` and the optimisation level below. Object sizes are before linking;"
echo "\"linked\" is \`solve_probe.elf\` (\`ports/cortex-m/solve_probe.c\`: one robust"
echo "\`flowcal_solve()\` call and \`flowcal_status_str()\`, linked with \`--gc-sections\`"
echo "against libm and libc only, no printf or startup code)."
echo
echo "A user's build takes the same flags: the top-level project configured with"
echo "\`--toolchain ports/cortex-m/toolchain-cortex-m4f.cmake -DCMAKE_BUILD_TYPE=MinSizeRel\`"
echo "(the toolchain file's real type is float, the FPU's) builds m4f-Os's objects, byte"
echo "for byte; with \`-DFLOWCAL_CONFIG_FILE=\$PWD/configs/flowcal_NAME.h\`, m4f-Os+NAME's"
echo "(\`tools/ci/minsizerel.sh\` checks both, the full and the egomotion configuration, in"
echo "\`tools/check.sh\`)."
echo

rm -f "$base.summary"
for cfg in $configs; do
    m=""
    build "$cfg"
    dir="$base-$cfg"
    case $cfg in
        m4f-*) what="Cortex-M4F (\`-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard\`), float" ;;
        m7-*) what="Cortex-M7 (\`-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard\`), double" ;;
    esac
    opt=${cfg#*-}
    case $cfg in
        *+*) what="$what, configs/flowcal_${cfg#*+}.h" ;;
    esac
    echo "## $cfg: $what, -${opt%%+*}"
    echo
    echo "### Library objects"
    echo
    object_sizes "$dir"
    echo
    echo "### Linked (solve_probe.elf)"
    echo
    linked_sizes "$dir/solve_probe.elf.map"
    echo
    echo "### Stack"
    echo
    stack_report "$dir" "$root"
    echo
    if [ "$root" = flowcal_solve ] && command -v qemu-system-arm >/dev/null 2>&1; then
        case $cfg in m4f-*) board=mps2-an386 ;; *) board=mps2-an500 ;; esac
        m=$("$port/run-qemu.sh" $board "$dir/stack_measure.elf" 2>&1 |
            sed -n 's/^flowcal_solve stack: max \([0-9]*\) bytes measured (\(.*\)),.*/\1 bytes (\2)/p')
        echo "Measured on QEMU $board (\`stack_measure.elf\`: every estimator, with and"
        echo "without LMedS, exact and noisy data with 25 % outliers, n = 8 to 1000; the"
        echo "lowest stack word written below the caller's SP): **${m:-failed}**."
        echo
    fi
    # the summary's row: the library's linked code and read-only data, the stack bound
    linked_sizes "$dir/solve_probe.elf.map" | awk -F'|' -v c="$cfg" -v m="${m:-}" \
        '$2 ~ /libflowcal/ { printf "| %s | %d | %d | %.1f KiB | %s |\n", c, $3, $4, ($3 + $4) / 1024, m }' \
        >>"$base.summary"
done
echo "## Summary: what a firmware links"
echo
echo "libflowcal in solve_probe.elf, per build (the configurations: configs/ and"
echo "flowcal_config.h; the models each carries: all in m4f-Os, m4f-O2 and m7-O2; known"
echo "focal with and without a gyro in +egomotion and +egomotion_min; no FLOWCAL_MODEL_FREE"
echo "in +no_zoom), with the stack measured on the board:"
echo
echo "| build | .text | .rodata | total | stack measured |"
echo "|-------|------:|--------:|------:|----------------|"
cat "$base.summary"
rm -f "$base.summary"
echo
