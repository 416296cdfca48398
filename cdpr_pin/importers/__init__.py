"""Importers of robot descriptions from other tools: the Bologna cdpr_matlab JSON
(:mod:`.grab_json`) and CASPR's XML models (:mod:`.caspr`). They sit above the statics layer
because an imported robot gets a home pose inside its workspace (an equilibrium)."""
