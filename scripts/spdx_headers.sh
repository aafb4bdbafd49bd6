#!/usr/bin/env bash
# Put '# SPDX-License-Identifier: Apache-2.0' first in every tracked .py that lacks it (after a
# #! line); test/repo/test_lint.py checks that every file has it. Run from the repository root.
set -euo pipefail
git ls-files '*.py' | grep -v '^vendor/' | while read -r f; do
    grep -q '^# SPDX-License-Identifier: ' "$f" && continue
    if [ ! -s "$f" ]; then
        echo '# SPDX-License-Identifier: Apache-2.0' >"$f"
    elif head -1 "$f" | grep -q '^#!'; then
        sed -i '1a # SPDX-License-Identifier: Apache-2.0' "$f"
    else
        sed -i '1i # SPDX-License-Identifier: Apache-2.0' "$f"
    fi
done
