# a 6-element uniform circular array, adjacent elements half a wavelength apart (5 nulls)
pattern: array
layout: uca
elements: 6
spacing_wavelengths: 0.5
orientation_deg: 0.0
floor_db: -40.0
