"""One warm-starter for every contact structure: a layout-free representation of a solution (`limbwise`), a
family-free task encoding (`encoding`), one network (`model`), its data (`data`), training (`train`) and the
guess provider (`guesser`). See docs/general-warm-start.md."""
