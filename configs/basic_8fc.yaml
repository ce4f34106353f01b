# "Our Method (8 FC layers)": the paper's setup (paper_table1.yaml: Table 1's rollouts and
# schedule, the world's 1-degree turns) with 8 fully connected layers.
base: paper_table1.yaml
model:
  layers: 8   # paper_table1.yaml: 4
