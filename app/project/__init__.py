"""The project document: model, file format, undo commands, settings/recent/autosave."""
