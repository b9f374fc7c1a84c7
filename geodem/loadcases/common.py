"""Pieces shared by the load cases."""


def stop_and_analysis(test):
    """The ``stop`` and ``analysis`` entries from a ``[test]`` section."""
    stop = {"max_strain": float(test.max_strain), "drop_fraction": float(test.drop_fraction),
            "min_strain_after_peak": float(test.min_strain_after_peak),
            "max_steps": int(test.max_steps),
            # a stress drop without any broken bond is a seating or settling
            # transient, not failure
            "require_breaks": True}
    analysis = {"modulus_window": [float(x) for x in test.modulus_window],
                "crack_initiation_fraction": float(test.crack_initiation_fraction),
                "dynamic_ratio": float(test.dynamic_ratio),
                "quasi_static_limit": float(test.quasi_static_limit),
                "vtk_strains": [float(x) for x in test.vtk_strains]}
    return stop, analysis
