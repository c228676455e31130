#!/usr/bin/env bash
# The README's first command: installs the Debian packages, builds Helica (Release), and runs
# the main job: scenario S2 as a quick study (examples/mbd/s2_p6_quick.toml): the P6 twin-screw
# craft driven at two speeds on Earth and on the Moon, each on its own settled bed, with the
# gravity-variant scaling law's prediction beside the lunar runs. A few minutes on 2 cores;
# the settled beds are reused on the next run.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)" --target helica
./build/helica info examples/mbd/s2_p6_quick.toml
./build/helica study examples/mbd/s2_p6_quick.toml --threads "$(nproc)"
