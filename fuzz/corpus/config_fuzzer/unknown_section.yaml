robot: {plugin: bullet_pa10}
extras:
  - 1
  - {a: b}
"": x
