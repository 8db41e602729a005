"""The embedded default walk: a deterministic synthetic street, for machines with no data.

``synthetic.generate_walk(seed)`` renders a route and a repeat walk of one procedurally
drawn street (``textures`` draws façades, ground and street furniture, ``street`` lays
them out and lights them, ``render`` projects textured planes with homographies) plus
ground truth and landmarks. ``python -m intoer_app.demo.check`` measures how hard the
walk is for the shipped embedder and matchers.
"""
