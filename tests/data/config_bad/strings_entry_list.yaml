# nested list in a list of paths
backend:
  search_path: [[a]]
