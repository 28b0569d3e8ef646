#!/usr/bin/env bash
# Live view of the dockhil LCM channels in lcm-spy, with the dockhil_lcm types decoded.
#
# Debian 12's /usr/bin/lcm-spy passes -Xincgc, which OpenJDK 17 refuses, so this script starts
# lcm.spy.Spy itself with lcm.jar, jchart2d.jar and the project's types jar on the CLASSPATH
# (lcm-spy finds message types only in jars on the CLASSPATH, matched by fingerprint).
#
# Usage: tools/lcm-spy.sh [--build-dir DIR] [--check] [lcm-spy options, e.g. -l URL]
#   --build-dir DIR  build tree holding lcmtypes/dockhil_lcmtypes.jar (or DOCKHIL_BUILD_DIR=DIR;
#                    default: the installed jar when this script is the installed one,
#                    <datadir>/dockhil/tools/lcm-spy.sh -> <datadir>/java/dockhil_lcmtypes.jar,
#                    else build/release of the checkout)
#   --check          headless check: the jars exist and Java loads lcm.spy.Spy (runs
#                    `lcm.spy.Spy --help`), then exits; no display needed
#   -l, --lcm-url=URL  LCM URL to listen on (default: LCM's, udpm://239.255.76.67:7667?ttl=0)
# Environment: DOCKHIL_LCM_TYPES_JAR=FILE  the types jar itself (overrides --build-dir)
#              LCM_JAR, JCHART2D_JAR       other locations of those jars
#              JAVA                        the java executable (default: java on PATH)
# Needs (Debian): default-jre (the headless JRE lacks AWT's X11 library; --check works with it)
# and a display, liblcm-java, libjchart2d-java;
# the types jar is built by `tools/build.sh` when javac is present (CMake option DOCKHIL_LCM_JAVA).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(dirname "$here")"
# Installed (cmake --install, docs/install.md): <datadir>/dockhil/tools/ beside <datadir>/java/.
installed_jar="$(dirname "$repo")/java/dockhil_lcmtypes.jar"

build_dir="${DOCKHIL_BUILD_DIR:-}"
check=0
spy_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build_dir="${2:?--build-dir needs a directory}"; shift 2 ;;
    --build-dir=*) build_dir="${1#*=}"; shift ;;
    --check) check=1; shift ;;
    *) spy_args+=("$1"); shift ;;
  esac
done

if [ -n "${DOCKHIL_LCM_TYPES_JAR:-}" ]; then
  types_jar="$DOCKHIL_LCM_TYPES_JAR"
elif [ -n "$build_dir" ]; then
  types_jar="$build_dir/lcmtypes/dockhil_lcmtypes.jar"
elif [ "$(basename "$repo")" = dockhil ] && [ -f "$installed_jar" ]; then
  types_jar="$installed_jar"
else
  types_jar="$repo/build/release/lcmtypes/dockhil_lcmtypes.jar"
fi
lcm_jar="${LCM_JAR:-/usr/share/java/lcm.jar}"
jchart_jar="${JCHART2D_JAR:-/usr/share/java/jchart2d.jar}"
java="${JAVA:-java}"

fail() { echo "lcm-spy.sh: $*" >&2; exit 1; }
command -v "$java" >/dev/null || fail "no '$java' on PATH (apt-get install default-jdk-headless)"
[ -f "$lcm_jar" ] || fail "$lcm_jar missing (apt-get install liblcm-java)"
[ -f "$jchart_jar" ] || fail "$jchart_jar missing (apt-get install libjchart2d-java)"
[ -f "$types_jar" ] || fail "$types_jar missing: build first (tools/build.sh release; needs javac and" \
                            "liblcm-java), or pass --build-dir / DOCKHIL_LCM_TYPES_JAR"

classpath="$lcm_jar:$jchart_jar:$types_jar"
java_opts=(-Djava.net.preferIPv4Stack=true -Xmx128m -Xms64m -ea)

if [ "$check" -eq 1 ]; then
  # Spy's usage text proves that Java resolved lcm.spy.Spy and its dependencies (it exits
  # non-zero after printing it, so the text is checked, not the status).
  out=$("$java" -Djava.awt.headless=true "${java_opts[@]}" -cp "$classpath" lcm.spy.Spy --help 2>&1 || true)
  grep -q "usage: lcm-spy" <<<"$out" || fail "java could not load lcm.spy.Spy: $out"
  msg="$("$java" -version 2>&1 | head -n1); lcm.spy.Spy loads"
  # With a JDK, also load every class of the types jar and print its LCM fingerprint, as lcm-spy's
  # type discovery does (Java's single-file source launcher).
  if "$java" --list-modules 2>/dev/null | grep -q '^jdk.compiler'; then
    src=$(mktemp -d)
    trap 'rm -rf "$src"' EXIT
    cat >"$src/CheckTypes.java" <<'EOF_JAVA'
import java.util.jar.JarFile;

public class CheckTypes {
  public static void main(String[] args) throws Exception {
    int n = 0;
    try (JarFile jar = new JarFile(args[0])) {
      for (var e : java.util.Collections.list(jar.entries())) {
        String name = e.getName();
        if (!name.endsWith(".class") || name.contains("$")) continue;
        Class<?> c = Class.forName(name.replace('/', '.').replaceAll("\\.class$", ""));
        if (!lcm.lcm.LCMEncodable.class.isAssignableFrom(c)) continue;
        long fp = c.getField("LCM_FINGERPRINT").getLong(null);
        System.out.printf("  %-32s fingerprint 0x%016x%n", c.getName(), fp);
        ++n;
      }
    }
    if (n == 0) throw new IllegalStateException("no LCM types in " + args[0]);
  }
}
EOF_JAVA
    types=$("$java" -Djava.awt.headless=true -cp "$classpath" "$src/CheckTypes.java" "$types_jar" 2>&1) ||
      fail "the types in $types_jar do not load: $types"
    echo "lcm-spy.sh: ok: $msg; types of $types_jar:"
    echo "$types"
  else
    echo "lcm-spy.sh: ok: $msg (no JDK: the classes of $types_jar were not loaded)"
  fi
  exit 0
fi

java_home=$(dirname "$(dirname "$(readlink -f "$(command -v "$java")")")")
[ -e "$java_home/lib/libawt_xawt.so" ] ||
  echo "lcm-spy.sh: warning: $java_home has no libawt_xawt.so (a headless JRE?): the window needs" \
       "apt-get install default-jre" >&2
[ -n "${DISPLAY:-}" ] || echo "lcm-spy.sh: warning: DISPLAY is not set; lcm-spy needs a display" >&2
exec "$java" "${java_opts[@]}" -cp "$classpath" lcm.spy.Spy "${spy_args[@]}"
