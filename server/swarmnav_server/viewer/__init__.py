"""The browser viewer: `swarmnav-server --viewer-port PORT` serves a page that draws the
live sessions (`http.ViewerServer`), fed by per-session latest-frame slots (`frames`)."""
