"""chatterlab — regenerative chatter of machine tools before the cut.

Layers (lower never imports higher, checked by ``tests/test_imports.py``): ``dynamics`` → ``fe`` →
``mechanics``/``drive``/``process`` → ``simulation``/``machine`` → ``identification``/``io`` →
``models`` → ``studies``/``report`` → ``cli``.

``machine`` holds the one machine type (``Machine``) and the registry of model-file formats, which
``models`` fills (``"cross-slide"``) and ``io.load_model`` dispatches through.  Below every layer:
``errors``, ``paths``, ``units`` and the package's private shared modules (``_config``, the one
TOML table checker; ``_files``, ``_reading``, ``_limits``, ``_validation``), which any part may import.
"""

__version__ = "0.1.0"
