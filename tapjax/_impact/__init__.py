"""Impact (layer 2): collision laws and the contact model, strikers and strikes, the
inverse impact problem, and what strikes can produce (impact cones)."""
