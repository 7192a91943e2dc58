"""Course authoring: stubs, notebooks, figures, reference renders, the student release and its
self-check."""
