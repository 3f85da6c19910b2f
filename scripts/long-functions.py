#!/usr/bin/env python3
"""Lists the tracked Rust functions longer than N lines (default 60), tests included, longest first.

Usage: python3 scripts/long-functions.py [N]   (from the repository root)
Counts from the `fn` line to its closing brace; braces inside strings (also those spanning lines),
char literals and `//` comments are skipped (raw strings are read as plain ones).
"""
import re, subprocess, sys
limit = int(sys.argv[1]) if len(sys.argv) > 1 else 60
files = subprocess.check_output(["git", "ls-files", "*.rs"], text=True).split()
pat = re.compile(r'^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(unsafe\s+)?(extern\s+"C"\s+)?(async\s+)?fn\s+(\w+)')
out = []
for f in files:
    lines = open(f).read().split("\n")
    i = 0
    while i < len(lines):
        m = pat.match(lines[i])
        if m:
            depth = 0; started = False; j = i; in_string = False
            while j < len(lines):
                s = re.sub(r"'(\\.|[^'\\])'", "''", lines[j]) if not in_string else lines[j]
                k = 0
                while k < len(s):
                    ch = s[k]
                    if in_string:
                        if ch == "\\": k += 1
                        elif ch == '"': in_string = False
                    elif ch == '"': in_string = True
                    elif s.startswith("//", k): break
                    elif ch == "{": depth += 1; started = True
                    elif ch == "}": depth -= 1
                    k += 1
                if started and depth <= 0: break
                if not started and not in_string and s.split("//")[0].rstrip().endswith(";"): break
                j += 1
            n = j - i + 1
            if started and n > limit:
                out.append((n, f"{f}:{i+1}", m.group(7)))
        i += 1
for n, loc, name in sorted(out, reverse=True):
    print(f"{n:4d} {loc} {name}")
