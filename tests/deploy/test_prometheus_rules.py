"""deploy/prometheus/hotfire_rules.yml read as an operator's tools read it: every alert rule has
a summary and a runbook_url, and each runbook_url names a section of docs/operations.md that
exists (GitHub's heading anchors, or an explicit <a id>), so that a page never links nowhere.
The rules' behaviour is promtool's test (ctest metrics.promtool)."""

import os
import re
import unittest

import yaml

SOURCE = os.environ["HOTFIRE_SOURCE_DIR"]
RULES = os.path.join(SOURCE, "deploy", "prometheus", "hotfire_rules.yml")
OPERATIONS = os.path.join(SOURCE, "docs", "operations.md")
PREFIX = "docs/operations.md#"


def heading_anchor(title):
    """GitHub's anchor of a Markdown heading: lower case, punctuation but '-' and '_' dropped,
    spaces to '-'."""
    text = re.sub(r"[`*]", "", title.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(markdown):
    """Every anchor of a Markdown page: its headings' (outside code blocks; a repeated heading gets
    -1, -2, ...) and explicit <a id="..."> / <a name="...">."""
    found, seen, fenced = set(), {}, False
    for line in markdown.splitlines():
        if line.startswith("```"):
            fenced = not fenced
            continue
        if fenced:
            continue
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            base = heading_anchor(m.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            found.add(base if n == 0 else "%s-%d" % (base, n))
        for explicit in re.findall(r"<a\s+(?:id|name)=\"([^\"]+)\"", line):
            found.add(explicit)
    return found


class RunbookUrlTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        with open(RULES, encoding="utf-8") as f:
            cls.rules = [r for g in yaml.safe_load(f)["groups"] for r in g["rules"] if "alert" in r]
        with open(OPERATIONS, encoding="utf-8") as f:
            cls.anchors = anchors(f.read())

    def test_the_anchor_rules_match_githubs(self):
        self.assertEqual(heading_anchor("HotfireDown"), "hotfiredown")
        self.assertEqual(heading_anchor("Draining on SIGTERM"), "draining-on-sigterm")
        self.assertEqual(heading_anchor("Kubernetes (deploy/k8s/)"), "kubernetes-deployk8s")
        self.assertEqual(anchors("# A\n```\n# not a heading\n```\n## A\n<a id=\"x-y\"></a>"), {"a", "a-1", "x-y"})

    def test_every_alert_has_a_runbook_url_into_operations_md_that_exists(self):
        self.assertGreaterEqual(len(self.rules), 8)
        for rule in self.rules:
            with self.subTest(alert=rule["alert"]):
                annotations = rule.get("annotations", {})
                self.assertIn("summary", annotations)
                url = annotations.get("runbook_url", "")
                self.assertTrue(url.startswith(PREFIX), "%s: runbook_url %r is not %s<anchor>"
                                % (rule["alert"], url, PREFIX))
                anchor = url[len(PREFIX):]
                self.assertIn(anchor, self.anchors, "%s: docs/operations.md has no section #%s"
                              % (rule["alert"], anchor))


if __name__ == "__main__":
    unittest.main()
