"""The firmware C code (generated pack/unpack + hand-written E2E) agrees with the Python codec.

A small harness is generated from the frame table, compiled with gcc against
``firmware-protocol/c`` and fed every golden vector; per frame it prints the E2E
status, the range verdict, the unpacked raw signals, the repacked payload and the
payload re-encoded from physical values.
"""

from __future__ import annotations

import shutil
import subprocess

import pytest

from beamrig.protocol import frames as F

from .conftest import FIRMWARE

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")

C_DIR = FIRMWARE / "c"


def _c_name(frame: F.Frame) -> str:
    return f"beamrig_{frame.name.lower()}"


def _all_signal_names(frame: F.Frame) -> list[str]:
    return (["crc", "counter"] if frame.protected else []) + [s.name for s in frame.signals]


def _case(frame: F.Frame) -> str:
    name = _c_name(frame)
    names = _all_signal_names(frame)
    lines = [f"    case 0x{frame.can_id:03X}: {{",
             f"        struct {name}_t msg, again;",
             f"        if (length != {frame.dlc}u) {{ printf(\"status=4\\n\"); return; }}",
             f"        {name}_unpack(&msg, data, length);"]
    if frame.protected:
        lines += [f"        struct beamrig_e2e_receiver *rx = &receivers[{frame.e2e_index}];",
                  "        int status = beamrig_e2e_check(rx, data, length);"]
    else:
        lines.append("        int status = 0;")
    in_range = " && ".join(f"{name}_{s}_is_in_range(msg.{s})" for s in names)
    lines += [f"        int in_range = {in_range};",
              "        if (!in_range && status != 1 && status != 3) status = 6;",
              "        printf(\"status=%d raw=\", status);"]
    for i, s in enumerate(names):
        lines.append(f"        printf(\"{',' if i else ''}%lld\", (long long)msg.{s});")
    lines += ["        uint8_t out[8] = {0};",
              f"        {name}_pack(out, &msg, sizeof out);",
              "        print_hex(\" repack=\", out, length);",
              f"        {name}_init(&again);"]
    for s in frame.signals:
        lines.append(f"        again.{s.name} = {name}_{s.name}_encode({name}_{s.name}_decode(msg.{s.name}));")
    lines += ["        uint8_t enc[8] = {0};",
              f"        {name}_pack(enc, &again, sizeof enc);"]
    if frame.protected:
        lines += ["        struct beamrig_e2e_sender tx;",
                  f"        beamrig_e2e_sender_init(&tx, {frame.e2e_index}u);",
                  "        tx.counter = data[1] & 0x0Fu;",
                  "        beamrig_e2e_protect(&tx, enc);"]
    lines += ["        print_hex(\" encoded=\", enc, length);", "        printf(\"\\n\");",
              "        return;", "    }"]
    return "\n".join(lines)


def harness_source() -> str:
    cases = "\n".join(_case(frame) for frame in F.FRAMES)
    return f"""
#include <stdio.h>
#include <string.h>
#include "beamrig.h"
#include "beamrig_e2e.h"

static struct beamrig_e2e_receiver receivers[16];

static void print_hex(const char *label, const uint8_t *data, size_t length)
{{
    printf("%s", label);
    for (size_t i = 0; i < length; i++) printf("%02x", data[i]);
}}

static void handle(unsigned id, const uint8_t *data, size_t length)
{{
    switch (id) {{
{cases}
    default:
        printf("status=5\\n");
    }}
}}

int main(void)
{{
    char line[128];
    int current = -1;
    while (fgets(line, sizeof line, stdin)) {{
        int case_index;
        unsigned id;
        char hex[40] = "";
        if (sscanf(line, "%d %x %39s", &case_index, &id, hex) < 2) return 2;
        if (strcmp(hex, "-") == 0) hex[0] = 0;
        if (case_index != current) {{
            for (unsigned i = 0; i < 16; i++) beamrig_e2e_receiver_init(&receivers[i], (uint8_t)i);
            current = case_index;
        }}
        uint8_t data[16];
        size_t length = strlen(hex) / 2;
        for (size_t i = 0; i < length; i++) sscanf(&hex[2 * i], "%2hhx", &data[i]);
        handle(id, data, length);
    }}
    return 0;
}}
"""


@pytest.fixture(scope="module")
def harness(tmp_path_factory):
    build = tmp_path_factory.mktemp("c")
    source = build / "harness.c"
    source.write_text(harness_source())
    exe = build / "harness"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-Wno-unused-parameter",
                    f"-I{C_DIR}", str(source), str(C_DIR / "beamrig.c"), str(C_DIR / "beamrig_e2e.c"),
                    "-lm", "-o", str(exe)], check=True, capture_output=True, text=True)
    return exe


def _parse(line: str) -> dict:
    return dict(field.split("=", 1) for field in line.split())


def test_c_code_agrees_with_the_vectors(harness, vectors):
    entries = [(i, e) for i, case in enumerate(vectors["cases"]) for e in case["frames"]]
    stdin = "".join(f"{i} {e['id']} {e['data'] or '-'}\n" for i, e in entries)
    out = subprocess.run([str(harness)], input=stdin, capture_output=True, text=True, check=True)
    lines = out.stdout.splitlines()
    assert len(lines) == len(entries)
    for (_, entry), line in zip(entries, lines):
        result = _parse(line)
        frame = F.BY_ID.get(int(entry["id"], 16))
        status = int(result["status"])
        expected = entry["status"]
        if frame is None or expected == "WRONG_DLC":
            assert status == (5 if frame is None else 4), entry
            continue
        if frame.protected or expected == "OUT_OF_RANGE":
            assert status == ["OK", "REPEATED", "WRONG_SEQUENCE", "WRONG_CRC", "WRONG_DLC",
                              "UNKNOWN_ID", "OUT_OF_RANGE"].index(expected), entry
        else:  # SYNC/heartbeat sequence checks are the receiver's, not the harness's
            assert status == 0, entry
        assert result["repack"] == entry["data"], entry
        if "values" in entry:
            raw = [int(v) for v in result["raw"].split(",")][2 if frame.protected else 0:]
            for sig, value in zip(frame.signals, raw):
                assert value == round(entry["values"][sig.name] / sig.scale), (entry, sig.name)
        if expected in ("OK", "WRONG_SEQUENCE", "REPEATED", "OUT_OF_RANGE"):
            assert result["encoded"] == entry["data"], entry
