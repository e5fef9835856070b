pattern: two_element
spacing_wavelengths: 0.25
floor_db: -40.0
