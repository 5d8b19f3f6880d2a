"""chatterlab — regenerative chatter of machine tools before the cut.

Layers (lower never imports higher): ``dynamics`` → ``fe``/``mechanics`` → ``drive`` →
``process``/``simulation``/``identification`` → ``io``/``models``/``studies`` → ``report``/``cli``.
"""

__version__ = "0.1.0"
