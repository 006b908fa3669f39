"""The scene catalogue (TOML files). ``parsph scenes`` lists them."""
