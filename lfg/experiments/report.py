"""A report as a list of blocks, written as Markdown and as HTML (everything escaped)."""

from __future__ import annotations

import html
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lfg.fileio import atomic_write


@dataclass
class Report:
    """Headings, paragraphs, tables and images, in order."""

    title: str
    blocks: list[tuple[str, Any]] = field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(("heading", (level, text)))

    def text(self, text: str) -> None:
        self.blocks.append(("text", text))

    def table(self, header: list[str], rows: list[list[Any]]) -> None:
        self.blocks.append(("table", (header, rows)))

    def image(self, path: str, caption: str) -> None:
        self.blocks.append(("image", (path, caption)))

    def markdown(self) -> str:
        out = [f"# {self.title}", ""]
        for kind, b in self.blocks:
            if kind == "heading":
                out += ["#" * b[0] + " " + b[1], ""]
            elif kind == "text":
                out += [b, ""]
            elif kind == "table":
                header, rows = b
                out.append("| " + " | ".join(header) + " |")
                out.append("|" + "---|" * len(header))
                out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
                out.append("")
            elif kind == "image":
                out += [f"![{b[1]}]({b[0]})", "", f"*{b[1]}*", ""]
        return "\n".join(out)

    def html(self) -> str:
        e = html.escape
        out = [
            "<!doctype html><html><head><meta charset='utf-8'>",
            f"<title>{e(self.title)}</title><style>body{{font-family:sans-serif;max-width:"
            "1000px;margin:auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;"
            "padding:3px 8px;text-align:right}img{max-width:100%}</style></head><body>",
            f"<h1>{e(self.title)}</h1>",
        ]
        for kind, b in self.blocks:
            if kind == "heading":
                out.append(f"<h{b[0]}>{e(b[1])}</h{b[0]}>")
            elif kind == "text":
                out.append(f"<p>{e(b)}</p>")
            elif kind == "table":
                header, rows = b
                out.append(
                    "<table><tr>" + "".join(f"<th>{e(str(h))}</th>" for h in header) + "</tr>"
                )
                out += [
                    "<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in r) + "</tr>" for r in rows
                ]
                out.append("</table>")
            elif kind == "image":
                out.append(
                    f"<figure><img src='{e(b[0])}' alt='{e(b[1])}'>"
                    f"<figcaption>{e(b[1])}</figcaption></figure>"
                )
        out.append("</body></html>")
        return "\n".join(out)

    def write(self, out_dir: Path, results: dict[str, Any]) -> None:
        atomic_write(out_dir / "report.md", lambda p: p.write_text(self.markdown()))
        atomic_write(out_dir / "report.html", lambda p: p.write_text(self.html()))
        atomic_write(
            out_dir / "results.json",
            lambda p: p.write_text(json.dumps(results, indent=1, default=_plain)),
        )


def _plain(x: Any) -> Any:
    import numpy as np

    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)
