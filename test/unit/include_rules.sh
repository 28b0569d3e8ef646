#!/usr/bin/env bash
# Dependency rules that hold today (shared style, "Dependency rules worth keeping"), checked on the
# include lines; the link side is in the CMake targets (cmake --graphviz). Run from the source root.
#   - The model is pure: include/dockhil/model and src/model include only model headers.
#   - Bus protocols know no physics: include/dockhil/io and src/io include only io headers and
#     the shared value types, model/types.h.
set -u
status=0
includes() { grep -rnE '#include +[<"]dockhil/' "$@"; }

bad=$(includes include/dockhil/model src/model | grep -vE '[<"]dockhil/model/')
if [ -n "$bad" ]; then echo "model includes a header outside model/:"; echo "$bad"; status=1; fi

bad=$(includes include/dockhil/io src/io | grep -vE '[<"]dockhil/(io/|model/types\.h)')
if [ -n "$bad" ]; then echo "io includes a header other than io/ and model/types.h:"; echo "$bad"; status=1; fi

[ "$status" -eq 0 ] && echo "include rules: model pure, io on model/types.h only"
exit "$status"
