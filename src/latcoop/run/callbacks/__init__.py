"""Lightning callbacks shipped with latcoop."""
