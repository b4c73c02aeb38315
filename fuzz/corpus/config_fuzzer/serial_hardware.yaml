include: hardware.yaml
robot: {port: /nonexistent/tty, baud: 9600, retries: 0}
vision: {sources: [0, 1], drain: false}
pretrain: {vision: projected, threads: 2, episodes: 10, batch: 3}
