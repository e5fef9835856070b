# an adaptive array (uavswarm.physics.antenna.ArrayAntenna): steered to each partner, nulls at the
# elements - 1 strongest jammers; values = its defaults (a 4-element ULA at half a wavelength)
pattern: array
layout: ula            # ula | uca
elements: 4
spacing_wavelengths: 0.5
orientation_deg: 0.0   # the ULA's axis (the UCA's first element) in the world frame
floor_db: -40.0        # the deepest null a real array reaches
