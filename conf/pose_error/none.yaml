# Exact poses: every agent reports where it truly is (the default).
name: none
