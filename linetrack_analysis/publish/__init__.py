"""The presentation tier: figures, executed notebooks and the PDF reports.

- :mod:`.plots`: the figures (matplotlib, no pyplot state).
- :mod:`.report`: the verification as Markdown and JSON.
- :mod:`.notebooks`: executed notebooks and PDFs (the ``notebooks`` extra).
"""
