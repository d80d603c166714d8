"""The application layer: the scripting API, the cascade, resumable stages, the command line, plots and runners."""
