"""Side panels: the mode picker with each mode's controls, solver parameters, view and
landmark-editing controls. Each panel edits the project model and follows its signals."""
