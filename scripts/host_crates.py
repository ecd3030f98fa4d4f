#!/usr/bin/env python3
"""The dependencies that only ever run on the build machine, and whether Cargo.toml names them.

Cargo.toml compiles every dependency at opt-level 3 in the dev profile
(`[profile.dev.package."*"]`), and that setting also reaches the proc macros, the build
scripts and what they use (cargo ranks a `package."*"` override above `build-override`).
Optimising syn, serde_derive and the rest cost about four of the test command's cold
minutes for nothing the tests run, so Cargo.toml names each of them with opt-level 0.
This script lists them from `cargo metadata` (for this machine's target) and exits 1 with
the names Cargo.toml is missing, so that a new proc macro is added to the list.

A crate is build-machine only when no path from a workspace member through normal (or,
from a member, dev) dependencies reaches it without passing through a proc macro: a
crate that the built program links as well (serde, memchr) keeps opt-level 3.
"""

import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def host_only() -> set[str]:
    host = re.search(r"^host: (\S+)$", subprocess.check_output(["rustc", "-vV"], text=True), re.M)
    assert host, "rustc -vV names no host"
    meta = json.loads(
        subprocess.check_output(
            ["cargo", "metadata", "--format-version", "1", "--filter-platform", host.group(1)],
            cwd=ROOT,
            text=True,
        )
    )
    packages = {p["id"]: p for p in meta["packages"]}
    nodes = {n["id"]: n for n in meta["resolve"]["nodes"]}
    members = set(meta["workspace_members"])

    def proc_macro(pid: str) -> bool:
        return any("proc-macro" in t["kind"] for t in packages[pid]["targets"])

    linked: set[str] = set()
    stack = list(members)
    while stack:
        pid = stack.pop()
        if pid in linked:
            continue
        linked.add(pid)
        for dep in nodes[pid]["deps"]:
            kinds = {k["kind"] for k in dep["dep_kinds"]}
            normal = None in kinds or (pid in members and "dev" in kinds)
            if normal and not proc_macro(dep["pkg"]):
                stack.append(dep["pkg"])
    linked_names = {packages[p]["name"] for p in linked}
    return {packages[p]["name"] for p in set(nodes) - linked} - linked_names


def named_in_manifest() -> set[str]:
    text = (ROOT / "Cargo.toml").read_text()
    return set(re.findall(r'^\[profile\.dev\.package\."?([A-Za-z0-9_-]+)"?\]\nopt-level = 0$', text, re.M))


def main() -> int:
    missing = sorted(host_only() - named_in_manifest())
    if missing:
        print("these run only on the build machine but Cargo.toml compiles them at opt-level 3;")
        print("add each to Cargo.toml as [profile.dev.package.NAME] opt-level = 0:")
        print("\n".join(f"  {name}" for name in missing))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
