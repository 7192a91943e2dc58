"""The renderer around the reference pipeline: the scene model, TOML scene files, the compiled
fast path and the OpenGL second opinion."""
