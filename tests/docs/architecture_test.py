"""docs/architecture.md's target table against the build's target graph.

CMake writes BUILD/target_graph.txt (cmake/EmbertTargetGraph.cmake): every
library and program outside tests/ with the project libraries it links
directly. Each of them must have a row in the table, and the row's "links"
column must name exactly those libraries."""
import os
import re
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("EMBERT_BINARY_DIR", os.path.join(ROOT, "build"))


def read_graph(path):
    graph = {}
    with open(path) as f:
        for line in f:
            name, _, deps = line.rstrip("\n").partition(":")
            graph[name.strip()] = set(deps.split())
    return graph


def read_table(path):
    """{target: set of backticked project names in its links column}."""
    rows = {}
    with open(path) as f:
        text = f.read()
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 3 or not cells[0].startswith("`"):
            continue
        name = cells[0].strip("`")
        rows[name] = set(re.findall(r"`([A-Za-z0-9_-]+)`", cells[2]))
    return rows


def mismatches(graph, table):
    """What the table gets wrong about the graph, one line each."""
    out = []
    for target, deps in sorted(graph.items()):
        if target not in table:
            out.append(f"docs/architecture.md has no row for {target}")
            continue
        # names in the links column that are targets are its links; others are prose
        documented = {d for d in table[target] if d in graph}
        if documented != deps:
            out.append(f"{target}: the doc says {sorted(documented)}, CMake links {sorted(deps)}")
    for target in sorted(set(table) - set(graph)):
        out.append(f"docs/architecture.md lists {target}, which the build does not define")
    return out


class ArchitectureTargets(unittest.TestCase):
    def test_the_table_names_every_target_and_its_links(self):
        graph = read_graph(os.path.join(BUILD, "target_graph.txt"))
        table = read_table(os.path.join(ROOT, "docs", "architecture.md"))
        self.assertGreater(len(graph), 5)
        self.assertEqual(mismatches(graph, table), [])

    def test_a_missing_link_an_extra_row_and_a_missing_row_are_caught(self):
        graph = {"embert_a": {"embert_b"}, "embert_b": set(), "embert_c": set()}
        table = {"embert_a": {"embert_c"}, "embert_b": set(), "embert_gone": set()}
        found = mismatches(graph, table)
        self.assertEqual(len(found), 3, found)


if __name__ == "__main__":
    unittest.main()
