"""The linear stability problem (section 4): the operator, the resolved spectrum, modes, adjoints, mechanisms
and perturbed fields."""
