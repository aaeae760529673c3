# No callbacks (the progress display is still added by latcoop).
{}
