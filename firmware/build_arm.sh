#!/bin/sh
# Cross-compile every firmware source for the Cortex-M4F into a static
# library and print its size. Any warning fails the build (-Werror).
# Usage: firmware/build_arm.sh [output-dir]   (default: /tmp/kiwi-fw-arm)
set -eu

here=$(cd "$(dirname "$0")" && pwd)
out=${1:-/tmp/kiwi-fw-arm}
cc=${ARM_CC:-arm-none-eabi-gcc}
ar=${ARM_AR:-arm-none-eabi-ar}
size=${ARM_SIZE:-arm-none-eabi-size}
cflags="-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 \
 -Wall -Wextra -Werror -std=c99 -pedantic -Os -ffunction-sections -fdata-sections \
 -fsingle-precision-constant -Wdouble-promotion"

mkdir -p "$out/obj"
rm -f "$out"/obj/*.o "$out/libkiwi_firmware.a"
for src in "$here"/src/*.c; do
  obj="$out/obj/$(basename "${src%.c}").o"
  # shellcheck disable=SC2086
  $cc $cflags -I"$here/include" -c "$src" -o "$obj"
done
$ar rcs "$out/libkiwi_firmware.a" "$out"/obj/*.o
$size -t "$out/libkiwi_firmware.a"
