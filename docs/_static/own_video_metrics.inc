.. list-table::
   :header-rows: 1

   * - method
     - Abs Rel
     - Sq Rel
     - RMSE
     - δ<1.25
     - normal median°
   * - constant (median-scaled)
     - 0.840
     - 9.455
     - 14.127
     - 0.185
     - 90.0
   * - model
     - 0.147
     - 1.142
     - 6.411
     - 0.780
     - 30.9
