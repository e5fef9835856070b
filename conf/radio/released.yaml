preset: released   # the authors' notebooks, their three quirks included (README)
