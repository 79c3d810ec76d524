# no such scenario
scenario: nowhere.yaml
