robot: {plugin: bullet_pa10
vision: [rendered
