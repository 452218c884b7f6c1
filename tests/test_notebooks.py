"""Every notebook executes, its stored outputs are current, and the combined PDF is built."""

from __future__ import annotations

import itertools

import nbformat
import pytest

from linetrack_analysis.publish import notebooks as publish

pytestmark = pytest.mark.notebook


@pytest.fixture(scope="module")
def executed():
    return {path.name: (path, publish.execute_notebook(path)) for path in publish.notebook_paths()}


def test_there_are_chapters_in_reading_order():
    names = [p.name for p in publish.notebook_paths()]
    assert len(names) >= 6 and names == sorted(names)


def test_notebooks_execute_without_error(executed):
    for name, (_, nb) in executed.items():
        errors = [
            o
            for c in nb.cells
            if c.cell_type == "code"
            for o in c.get("outputs", [])
            if o.output_type == "error"
        ]
        assert not errors, name


def test_stored_outputs_match_a_fresh_run(executed):
    for name, (path, fresh) in executed.items():
        stored = nbformat.read(path, as_version=4)
        assert publish.comparable_outputs(stored) == publish.comparable_outputs(fresh), (
            f"{name}: stored outputs are stale; run `make report` to refresh them"
        )


def test_notebook_metadata_fixes_title_authors_date(executed):
    for name, (path, _) in executed.items():
        meta = nbformat.read(path, as_version=4).metadata
        assert (
            meta.get("title") and meta.get("authors") and meta.get("date") == publish.REPORT_DATE
        ), name
        assert meta["kernelspec"]["name"] == "linetrack-analysis"


def test_stored_notebooks_have_no_timings(executed):
    for path, _ in executed.values():
        text = path.read_text()
        assert '"execution"' not in text and "iopub.execute_input" not in text


def test_combined_pdf_contains_the_equation_table_and_kurashiki(executed, tmp_path):
    from pypdf import PdfReader

    from linetrack_analysis.numeric import linearization, scenario, sweep
    from linetrack_analysis.paper import verification

    grid = sweep.grid_from_dict(
        {
            "K1": {"values": [0.1]},
            "K2": {"values": [1.0, 3.0]},
            "K3": {"values": [10.0]},
            "s": {"values": [0.5]},
            "integration": {"validate": 1},
        }
    )
    facts = {
        "verification": verification.verify().to_json(),
        "linearization": linearization.linearize(scenario.paper_scenario()).to_json(),
        "sweep": sweep.run_sweep(grid, scenario.paper_scenario()).summary(),
    }
    nb = publish.combined_notebook(
        publish.summary_notebook(facts), [nb for _, nb in executed.values()]
    )
    pdf = tmp_path / "linetrack-report.pdf"
    publish.export_pdf(nb, pdf)
    text = " ".join(" ".join(page.extract_text().split()) for page in PdfReader(pdf).pages)
    assert "Summary" in text and "differs" in text and "typo" in text
    assert "Kurashiki" in text and "Fig. 2 case" in text
    assert "2026-12-14" in text


def _split_streams(nb, interleave=False):
    """The same notebook with every stream output cut in two, as a loaded kernel may send it
    (with ``interleave``, an ``stderr`` piece between the halves)."""
    import copy

    nb = copy.deepcopy(nb)
    cut = 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        outputs = []
        for o in cell.get("outputs", []):
            if o.output_type == "stream" and len(o.text) > 1:
                k = len(o.text) // 2
                first, second = copy.deepcopy(o), copy.deepcopy(o)
                first.text, second.text = o.text[:k], o.text[k:]
                between = [nbformat.v4.new_output("stream", name="stderr", text="")]
                outputs += [first, *(between if interleave else []), second]
                cut += 1
            else:
                outputs.append(o)
        cell.outputs = outputs
    return nb, cut


def test_how_the_kernel_cut_its_streams_changes_nothing_stored_or_compared():
    # no kernel needed: the stored chapters, their streams cut on purpose
    for path in publish.notebook_paths():
        stored = nbformat.read(path, as_version=4)
        split, cut = _split_streams(stored)
        if not cut:
            continue
        assert publish.comparable_outputs(split) == publish.comparable_outputs(stored), path.name
        mixed, _ = _split_streams(stored, interleave=True)
        assert publish.comparable_outputs(mixed) == publish.comparable_outputs(stored), path.name
        merged = publish.coalesce_streams(split)
        n = sum(len(c.get("outputs", [])) for c in merged.cells)
        assert n < sum(len(c.get("outputs", [])) for c in split.cells), path.name
        # what the kernel sent as one text per stream is one stream output once stored
        for cell in merged.cells:
            kinds = [(o.output_type, o.get("name")) for o in cell.get("outputs", [])]
            for a, b in itertools.pairwise(kinds):
                assert not (a == b and a[0] == "stream"), path.name


def test_a_changed_printed_line_is_still_seen():
    path = publish.notebook_paths()[5]
    stored = nbformat.read(path, as_version=4)
    changed, cut = _split_streams(stored)
    assert cut
    for cell in changed.cells:
        for o in cell.get("outputs", []):
            if o.output_type == "stream" and o.name == "stdout" and o.text:
                o.text = o.text.replace("0", "1", 1) if "0" in o.text else o.text + "x"
                break
    assert publish.comparable_outputs(changed) != publish.comparable_outputs(stored)
