"""Print the N-th fenced shell block (1-based) of the README's "Quick start" section."""

import re
import sys


def quick_start_blocks(text: str) -> list[str]:
    """Return the fenced shell blocks of the first "Quick start" section."""
    level = None
    blocks: list[str] = []
    cur: list[str] | None = None
    fence = False
    for line in text.splitlines():
        if line.startswith("```"):
            if level is not None:
                if not fence:
                    lang = line[3:].strip().lower()
                    cur = [] if lang in ("", "bash", "sh", "shell", "console") else None
                elif cur is not None:
                    blocks.append("\n".join(cur))
                    cur = None
            fence = not fence
            continue
        if fence:
            if cur is not None:
                cur.append(line)
            continue
        m = re.match(r"^(#+)\s+(.*)$", line)
        if m:
            if level is None:
                if re.match(r"quick\s*-?\s*start", m.group(2), re.I):
                    level = len(m.group(1))
            elif len(m.group(1)) <= level:
                break
    return blocks


if __name__ == "__main__":
    path, n = sys.argv[1], int(sys.argv[2])
    blocks = quick_start_blocks(open(path, encoding="utf-8").read())
    if len(blocks) != 2:
        sys.exit(f"README Quick start must hold exactly 2 shell blocks, found {len(blocks)}")
    print(blocks[n - 1])
