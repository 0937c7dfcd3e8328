"""Plant models and the diagrams that wire them."""
