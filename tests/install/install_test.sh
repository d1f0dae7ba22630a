#!/usr/bin/env bash
# install_test.sh BUILD_DIR SOURCE_DIR: installs the build into a temporary prefix and
# builds against it from outside the tree, as a user would (docs/install.md):
#   - examples/ with find_package(stamo CONFIG) (stamo::client) and pkg-config stamo-c;
#   - tests/install/consumer with stamo::planner, run on a shipped bundle;
#   - checks that the client library and the client program do not load libtorch;
#   - both installed clients (C++ and C) get the same plan from the installed
#     `stamo serve --test-backend test` on DDS domain 58, loopback only.
set -euo pipefail
build=$1 src=$2
P=$(mktemp -d "${TMPDIR:-/tmp}/stamo-install.XXXXXX")
server=
cleanup() {
  if [[ -n $server ]]; then kill "$server" 2> /dev/null || true; wait "$server" 2> /dev/null || true; fi
  rm -rf "$P"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$P/prefix" > "$P/install.log"
pre=$P/prefix
libdir=$(sed -n 's|^libdir=${prefix}/||p' "$(find "$pre" -name stamo-c.pc | head -1)")
for f in bin/stamo include/stamo/service/plan_client.h include/stamo/planner/planner.h \
         include/stamo/idl/plan.h share/stamo/idl/plan.idl "$libdir/cmake/stamo/stamoConfig.cmake" \
         "$libdir/cmake/stamo/stamoTargets.cmake" "$libdir/pkgconfig/stamo-c.pc" "$libdir/libstamo_idl.a"; do
  [[ -e $pre/$f ]] || fail "not installed: $f"
done
"$pre/bin/stamo" --help > /dev/null || fail "installed stamo --help"

# The installed service, started now so that it is up when the clients are built.
domain=58
export CYCLONEDDS_URI='<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces></General><Discovery><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex><LeaseDuration>1s</LeaseDuration></Discovery><Internal><SPDPResponseMaxDelay>20ms</SPDPResponseMaxDelay></Internal></Domain></CycloneDDS>'
"$pre/bin/stamo" serve --test-backend test --domain $domain > "$P/serve.log" 2>&1 &
server=$!

gen=(-G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$pre")
if command -v ccache > /dev/null; then gen+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache); fi
export PKG_CONFIG_PATH=$pre/$libdir/pkgconfig
cmake -S "$src/examples" -B "$P/examples" "${gen[@]}" > "$P/examples.log" || { cat "$P/examples.log"; fail "configure examples/"; }
cmake --build "$P/examples" > "$P/examples-build.log" || { cat "$P/examples-build.log"; fail "build examples/"; }

# The C client straight from pkg-config, without CMake.
cc -o "$P/c_client" "$src/examples/dds_client_c/plan_client.c" $(pkg-config --cflags --libs stamo-c) \
  || fail "cc with pkg-config stamo-c"
set +e
"$P/c_client" > /dev/null 2>&1; rc=$?
set -e
[[ $rc == 2 ]] || fail "c_client without arguments: exit $rc, expected its usage exit 2"

for bin in "$pre/$libdir/libstamo_client.so" "$P/examples/dds_client"; do
  ldd "$bin" > "$P/ldd.txt" || fail "ldd $bin"
  grep -q libddsc "$P/ldd.txt" || fail "$bin: ldd shows no libddsc"
  if grep -E 'libtorch|libc10|not found' "$P/ldd.txt"; then fail "$bin loads libtorch or misses a library"; fi
done

img=$src/examples/data
cpp=$("$P/examples/dds_client" --model test --start "$img/reach_start.png" --goal "$img/reach_goal.png" \
      --domain $domain --timeout-ms 60000 2> "$P/cpp.err") || { cat "$P/cpp.err" "$P/serve.log"; fail "installed C++ client"; }
c=$("$P/c_client" test "$img/reach_start.png" "$img/reach_goal.png" $domain 2> "$P/c.err") \
  || { cat "$P/c.err"; fail "C client (pkg-config)"; }
[[ $(head -1 <<< "$cpp") == "32 actions x 2 (chunk 4), confidence "* ]] || fail "C++ client printed: $(head -1 <<< "$cpp")"
# Same actions from both clients (the rows of numbers; the other lines differ).
rows() { grep -E '^ *-?[0-9]+\.[0-9]+( +-?[0-9]+\.[0-9]+)* *$' || true; }
[[ -n $(rows <<< "$cpp") && $(rows <<< "$cpp") == "$(rows <<< "$c")" ]] \
  || { printf 'C++ client:\n%s\nC client:\n%s\n' "$cpp" "$c"; fail "C and C++ clients got different actions"; }
kill "$server"; wait "$server" 2> /dev/null || true; server=

cmake -S "$src/tests/install/consumer" -B "$P/consumer" "${gen[@]}" > "$P/consumer.log" \
  || { cat "$P/consumer.log"; fail "configure the stamo::planner consumer"; }
cmake --build "$P/consumer" > "$P/consumer-build.log" || { cat "$P/consumer-build.log"; fail "build the consumer"; }
out=$("$P/consumer/plan_bundle" "$src/models/reach" "$src/examples/data/reach_start.png" "$src/examples/data/reach_goal.png")
[[ $out == ok\ * ]] || fail "plan_bundle printed '$out'"
echo "installed to a temporary prefix; examples/ (same plan over DDS from C++ and C), pkg-config stamo-c" \
  "and stamo::planner ($out) built and ran"
