#!/usr/bin/env bash
# Embedding check (ctest): the example uses only generated headers and online/; it must build
# with -std=c++17 -Wall -Wextra -Werror -fno-exceptions -fno-rtti, run, and cross-compile for a
# Cortex-M4 with a float table. Prints float-vs-double errors and the ARM code/data sizes.
# Usage: run.sh ALMMPC_CLI SOURCE_DIR WORK_DIR
set -euo pipefail
cli=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
eigen=$(pkg-config --cflags-only-I eigen3 | sed 's/-I/-isystem /g')
flags="-std=c++17 -O2 -Wall -Wextra -Werror -fno-exceptions -fno-rtti $eigen -I$src"
"$cli" grid --config "$src/configs/example1-circle.json" --out "$work/table.json" >/dev/null
"$cli" codegen --table "$work/table.json" --name Example1CircleTableFloat --scalar float --out-dir "$work" 2>/dev/null

echo "== native, double table (generated/Example1CircleTable.hpp)"
g++ $flags -I"$src/generated" -DALMMPC_HOSTED "$src/examples/embedded/controller_example.cpp" -o "$work/example_double"
"$work/example_double"
echo "== native, float table"
g++ $flags -I"$work" -DALMMPC_HOSTED -DALMMPC_TABLE=Example1CircleTableFloat \
  -DALMMPC_TABLE_HEADER='"Example1CircleTableFloat.hpp"' "$src/examples/embedded/controller_example.cpp" -o "$work/example_float"
"$work/example_float"
g++ $flags -I"$src/generated" -I"$work" "$src/tests/embedding/float_vs_double.cpp" -o "$work/float_vs_double"
"$work/float_vs_double"

echo "== arm-none-eabi-g++ -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16, float table"
arm-none-eabi-g++ -std=c++17 -Os -Wall -Wextra -Werror -fno-exceptions -fno-rtti -mcpu=cortex-m4 -mthumb \
  -mfloat-abi=hard -mfpu=fpv4-sp-d16 -ffunction-sections -fdata-sections $eigen -I"$src" -I"$work" \
  -DALMMPC_TABLE=Example1CircleTableFloat -DALMMPC_TABLE_HEADER='"Example1CircleTableFloat.hpp"' \
  "$src/examples/embedded/controller_example.cpp" --specs=nosys.specs -Wl,--gc-sections -o "$work/example_m4.elf"
arm-none-eabi-size "$work/example_m4.elf"

echo "== the firmware loop from the scenario alone (configs/car-loop.json: table, configuration, route; float)"
"$cli" grid --config "$src/configs/car-loop.json" --out "$work/car-loop.json" >/dev/null
"$cli" codegen --table "$work/car-loop.json" --config "$src/configs/car-loop.json" --path --name CarLoopFw \
  --scalar float --out-dir "$work" 2>/dev/null
g++ $flags -I"$work" -DALMMPC_HOSTED "$src/examples/embedded/firmware_example.cpp" -o "$work/firmware_host"
"$work/firmware_host"
arm-none-eabi-g++ -std=c++17 -O2 -Wall -Wextra -Werror -fno-exceptions -fno-rtti -mcpu=cortex-m4 -mthumb \
  -mfloat-abi=hard -mfpu=fpv4-sp-d16 -ffunction-sections -fdata-sections $eigen -I"$src" -I"$work" \
  "$src/examples/embedded/firmware_example.cpp" --specs=nosys.specs -Wl,--gc-sections -o "$work/firmware_m4.elf"
arm-none-eabi-size "$work/firmware_m4.elf"

echo "== the firmware loop identifying its delay (tests/embedding/car-loop-identify.json: vehicle.input_delay_range_s; float)"
"$cli" grid --config "$src/tests/embedding/car-loop-identify.json" --out "$work/car-loop-identify.json" >/dev/null
"$cli" codegen --table "$work/car-loop-identify.json" --config "$src/tests/embedding/car-loop-identify.json" --path \
  --name CarLoopIdFw --scalar float --out-dir "$work" 2>/dev/null
grep -q "kIdentifyDelay = true" "$work/CarLoopIdFwController.hpp"
g++ $flags -I"$work" -DALMMPC_HOSTED -DALMMPC_FIRMWARE=CarLoopIdFw "$src/examples/embedded/firmware_example.cpp" \
  -o "$work/firmware_id_host"
"$work/firmware_id_host"
arm-none-eabi-g++ -std=c++17 -O2 -Wall -Wextra -Werror -fno-exceptions -fno-rtti -mcpu=cortex-m4 -mthumb \
  -mfloat-abi=hard -mfpu=fpv4-sp-d16 -ffunction-sections -fdata-sections $eigen -I"$src" -I"$work" \
  -DALMMPC_FIRMWARE=CarLoopIdFw "$src/examples/embedded/firmware_example.cpp" --specs=nosys.specs \
  -Wl,--gc-sections -o "$work/firmware_id_m4.elf"
arm-none-eabi-size "$work/firmware_id_m4.elf"
echo "embedding: 3 passed, 0 failed"
