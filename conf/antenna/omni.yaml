pattern: omni
