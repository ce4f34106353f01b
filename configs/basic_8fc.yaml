# "Our Method (8 FC layers)": the default config with 8 fully connected layers.
model:
  layers: 8
